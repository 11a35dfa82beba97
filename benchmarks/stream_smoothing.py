"""What the service's reference low-pass does to a stream of steps: torque chatter, torque and lag.

    python benchmarks/stream_smoothing.py [--rate 60] [--seconds 8] [--axis front]

Motion software sends a target per axis 30 to 100 times a second; the service's ramp follows
the held targets within the axis' limits, and `motion.reference_bandwidth` low-passes what it
makes. The default machine runs the service in lock-step on the emulator, armed on the bench
cue streamed as native datagrams at --rate, once with the low-pass off (0: the ramp's output as
it is, the baseline of the same invocation) and once at each bandwidth given. Printed per run,
after the first two seconds: the reference's cycle-to-cycle acceleration change (rms), its
largest acceleration, the cycle-to-cycle change of the torque command (rms, N·m: the chatter), the
rms torque, the reference's rms distance from the streamed cue (the lag), and the torque
inverse's share of compensation at the end (its fast-reversal fade reads the reference).
Figures only.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.core import EmulatorCore  # noqa: E402
from gateway.bench.motions import library  # noqa: E402
from gateway.bench.variants import map_axes  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from gateway.machine import SupervisedGateway  # noqa: E402
from gateway.motion.setpoints import encode_native  # noqa: E402
from gateway.runners.lockstep import LockStep  # noqa: E402

START = 2.0  # s after arming: scored after


def run(cfg, axis: str, bandwidth: float, rate: float, seconds: float) -> dict:
    cfg = map_axes(cfg, lambda a: dataclasses.replace(a, motion=dataclasses.replace(a.motion, reference_bandwidth=bandwidth)))
    cue = library()[0]
    service = SupervisedGateway(cfg)
    emulator = EmulatorCore(cfg)
    runner = LockStep()
    period = 1.0 / cfg.cycle_hz
    runner.add(service, period)
    runner.add(emulator, emulator.tick_period, phase=period / 2)
    names = list(cfg.axes)
    state = {"next": 0.0, "seq": 0, "armed_at": None}
    rows: list[tuple] = []

    def tick(idx: int, t: float) -> None:
        if idx != 0:
            return
        if t >= state["next"]:
            at = state["armed_at"]
            v = float(cue(t - at).position) if at is not None else 0.0
            service.input.on_datagram(encode_native([v] * len(names), state["seq"]), t)
            state["seq"] += 1
            state["next"] += 1.0 / rate
        if state["armed_at"] is not None:
            a = service.gateway.axes[axis]
            r = a.reference
            rows.append((t - state["armed_at"], r.position, r.acceleration, a.torque, cue(t - state["armed_at"]).position))

    runner.run_until(1.5, tick)
    service.supervisor.arm(runner.t)
    state["armed_at"] = runner.t
    runner.run_until(runner.t + seconds, tick)
    x = np.array(rows)
    x = x[x[:, 0] >= START]
    reach = getattr(service.gateway.axes[axis].controller, "reach", float("nan"))
    return {"accel_change": float(np.sqrt(np.mean(np.diff(x[:, 2]) ** 2))), "accel_max": float(np.max(np.abs(x[:, 2]))),
            "torque_change": float(np.sqrt(np.mean(np.diff(x[:, 3]) ** 2))), "torque_rms": float(np.sqrt(np.mean(x[:, 3] ** 2))),
            "lag_rms": float(np.sqrt(np.mean((x[:, 1] - x[:, 4]) ** 2))), "reach": reach,
            "state": service.supervisor.state.value}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=60.0, help="datagrams per second (default 60)")
    ap.add_argument("--seconds", type=float, default=8.0, help="seconds armed (default 8)")
    ap.add_argument("--axis", default="front")
    ap.add_argument("--bandwidth", type=float, action="append", help="rad/s (repeat; default: 50, 100, 200)")
    args = ap.parse_args()
    cfg = load_preset("motion-base-3dof")
    if args.axis not in cfg.axes:
        ap.error(f"no axis {args.axis!r} (the machine has {', '.join(cfg.axes)})")
    if args.rate <= 0 or args.seconds <= START:
        ap.error(f"--rate must be > 0 and --seconds > {START:g}")
    bandwidths = [0.0] + (args.bandwidth or [50.0, 100.0, 200.0])
    base = None
    print(f"bench cue streamed at {args.rate:g} Hz to the service, axis {args.axis}, {args.seconds:g} s armed, "
          f"scored after {START:g} s")
    print(f"{'bandwidth':>10} {'Δa rms':>8} {'|a| max':>8} {'Δtorque rms':>12} {'ratio':>6} {'torque rms':>11} "
          f"{'lag rms':>9} {'reach':>6}")
    for w in bandwidths:
        m = run(cfg, args.axis, w, args.rate, args.seconds)
        base = base or m
        print(f"{w:>7g} r/s {m['accel_change']:>8.3f} {m['accel_max']:>8.3f} {m['torque_change']:>9.2f} N·m "
              f"{m['torque_change'] / base['torque_change']:>6.2f} {m['torque_rms']:>7.1f} N·m "
              f"{m['lag_rms'] * 1e3:>6.2f} mrad {m['reach']:>6.2f}  {m['state']}")
    print("Δa: the reference's cycle-to-cycle acceleration change (rad/s²); ratio: Δtorque against bandwidth 0 "
          "(the ramp's output as it is); lag: the reference's rms distance from the streamed cue; reach: the "
          "torque inverse's share of compensation at the end")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
