"""What the service makes of a motion stream: torque chatter, torque, compensation and latency, against
the motion itself.

    python benchmarks/stream_smoothing.py [--rate 60] [--jitter 0] [--seconds 8] [--axis front]
                                          [--controller NAME] [--case NAME ...]

Motion software sends a target per axis 30 to 100 times a second. The default machine runs the
service in lock-step on the emulator, armed on each case (library motions, seed 0) streamed as
native datagrams at --rate, each one delivered at the first cycle at least its due time plus a
seeded random delay of up to --jitter seconds. Three ways it reaches the controller:

- motion: the motion itself, exact, as the reference (what the bench library scores): the baseline;
- hold: input.interpolation = "hold" with motion.reference_bandwidth = 100 rad/s (the newest sample,
  the limited ramp and a low-pass);
- b-spline: input.interpolation = "b-spline" (the default), no low-pass.

Printed per case and path, after the first two seconds armed: the cycle-to-cycle change of the
torque command (rms, N·m: the chatter), the rms torque, the share of compensation the torque
inverse ends with, the reference's delay behind the motion (the shift that best aligns them), and
the load's rms distance from the motion. Then the median and worst ratio of chatter and torque to
the motion's own, per path. Figures only.
"""

from __future__ import annotations

import argparse
import dataclasses
import random
import statistics
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.core import EmulatorCore  # noqa: E402
from gateway.bench.motions import MotionFromArming, library  # noqa: E402
from gateway.bench.variants import map_axes, with_controller  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from gateway.machine import SupervisedGateway  # noqa: E402
from gateway.motion.setpoints import encode_native  # noqa: E402
from gateway.runners.lockstep import LockStep  # noqa: E402

START = 2.0  # s after arming: scored after
CASES = ("bench-cue", "tones-fast", "turbulence-s2-1", "washout", "slow-0.1Hz", "tiny-2.2mrad-3Hz")
PATHS = {"motion": None, "hold": ("hold", 100.0), "b-spline": ("b-spline", 0.0)}


def run(cfg, motion, path, axis: str, rate: float, jitter: float, seconds: float, seed: int = 0) -> dict:
    if path is not None:
        interpolation, bandwidth = path
        cfg = dataclasses.replace(cfg, input=dataclasses.replace(cfg.input, interpolation=interpolation))
        cfg = map_axes(cfg, lambda a: dataclasses.replace(a, motion=dataclasses.replace(a.motion,
                                                                                          reference_bandwidth=bandwidth)))
    service = SupervisedGateway(cfg)
    exact = MotionFromArming(service.supervisor, motion) if path is None else None
    if exact is not None:
        service.gateway.references = exact
    emulator = EmulatorCore(cfg)
    runner = LockStep()
    period = 1.0 / cfg.cycle_hz
    runner.add(service, period)
    runner.add(emulator, emulator.tick_period, phase=period / 2)
    names = list(cfg.axes)
    rng = random.Random(seed)
    state = {"due": 0.0, "deliver": 0.0, "seq": 0, "armed_at": None}
    rows: list[tuple] = []

    def tick(idx: int, t: float) -> None:
        if idx != 0:
            return
        at = state["armed_at"]
        while t >= state["deliver"]:
            v = float(motion(state["due"] - at).position) if at is not None else 0.0
            service.input.on_datagram(encode_native([v] * len(names), state["seq"]), t)
            state["seq"] += 1
            state["due"] += 1.0 / rate
            state["deliver"] = max(state["deliver"], state["due"] + rng.uniform(0.0, jitter))
        if at is not None:
            a = service.gateway.axes[axis]
            rows.append((t - at, a.reference.position, a.torque, motion(t - at).position,
                         a.load_position if a.load_position is not None else a.motor_position))

    runner.run_until(1.5, tick)
    service.supervisor.arm(runner.t)
    state["armed_at"] = runner.t
    state["due"] = state["deliver"] = runner.t
    if exact is not None:
        exact.armed_at = runner.t
    runner.run_until(runner.t + seconds, tick)
    x = np.array(rows)
    x = x[x[:, 0] >= START]
    shifts = range(0, int(0.1 / period))
    delay = min(shifts, key=lambda d: float(np.mean((x[d:, 1] - x[:len(x) - d, 3]) ** 2))) * period
    return {"chatter": float(np.sqrt(np.mean(np.diff(x[:, 2]) ** 2))), "torque": float(np.sqrt(np.mean(x[:, 2] ** 2))),
            "compensation": getattr(service.gateway.axes[axis].controller, "compensation", float("nan")),
            "delay": delay, "load_error": float(np.sqrt(np.mean((x[:, 4] - x[:, 3]) ** 2))),
            "state": service.supervisor.state.value}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=60.0, help="datagrams per second (default 60)")
    ap.add_argument("--jitter", type=float, default=0.0, help="largest random delivery delay, s (default 0)")
    ap.add_argument("--seconds", type=float, default=8.0, help="seconds armed (default 8)")
    ap.add_argument("--axis", default="front")
    ap.add_argument("--controller", help="a [controllers.NAME] of the machine (default: the machine's own)")
    ap.add_argument("--case", action="append", help=f"a library motion (repeat; default: {', '.join(CASES)})")
    args = ap.parse_args()
    cfg = load_preset("motion-base-3dof")
    if args.axis not in cfg.axes:
        ap.error(f"no axis {args.axis!r} (the machine has {', '.join(cfg.axes)})")
    if args.controller is not None:
        if args.controller not in cfg.controllers:
            ap.error(f"no controller {args.controller!r} (the machine has {', '.join(cfg.controllers)})")
        cfg = with_controller(cfg, args.controller)
    if args.rate <= 0 or args.seconds <= START or args.jitter < 0:
        ap.error(f"--rate must be > 0, --jitter >= 0 and --seconds > {START:g}")
    motions = {m.name: m for m in library()}
    cases = args.case or list(CASES)
    unknown = [c for c in cases if c not in motions]
    if unknown:
        ap.error(f"no library motion {', '.join(unknown)} (there are {', '.join(motions)})")
    print(f"streamed at {args.rate:g} Hz (delivery delay up to {args.jitter * 1e3:g} ms) to the service, axis "
          f"{args.axis}, {args.seconds:g} s armed, scored after {START:g} s")
    print(f"{'case':<16} {'path':<9} {'Δtorque rms':>12} {'torque rms':>11} {'comp.':>6} {'delay':>8} {'load error':>11}")
    ratios: dict[str, list[tuple[float, float]]] = {p: [] for p in PATHS if PATHS[p] is not None}
    for case in cases:
        base = None
        for label, path in PATHS.items():
            m = run(cfg, motions[case], path, args.axis, args.rate, args.jitter, args.seconds)
            base = base or m
            if path is not None:
                ratios[label].append((m["chatter"] / base["chatter"], m["torque"] / base["torque"]))
            print(f"{case:<16} {label:<9} {m['chatter']:>8.2f} N·m {m['torque']:>7.1f} N·m {m['compensation']:>6.2f} "
                  f"{m['delay'] * 1e3:>5.0f} ms {m['load_error'] * 1e3:>6.2f} mrad  {m['state']}", flush=True)
    print("of the motion's own (median / worst over the cases):")
    for label, rs in ratios.items():
        ch, tq = [r[0] for r in rs], [r[1] for r in rs]
        print(f"  {label:<9} chatter {statistics.median(ch):.2f} / {max(ch):.2f}, "
              f"torque {statistics.median(tq):.3f} / {max(tq):.3f}")
    print("Δtorque: the torque command's cycle-to-cycle change; comp.: the torque inverse's share of compensation "
          "at the end; delay: the shift that best aligns the reference with the motion; load error: the load's rms "
          "distance from the motion (the delay included)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
