"""The emulator's physics: its speed compiled against the same integrator run as Python, its CPU
cost in real time, and its accuracy against a 20 times finer grid.

    python benchmarks/physics_accuracy.py [--seconds 10] [--json]

- speed: lock-step runs of the default machine (gateway and emulator cores, simulated time),
  simulated axis-seconds per wall second, with the kernel compiled (numba), in a second process
  with NUMBA_DISABLE_JIT=1 (the same functions run as Python, on arrays), and with --baseline REV
  in a third process on that revision's tree (e.g. the pure-Python integrator before the kernel);
- emulator CPU: the process CPU time spent in the emulator core per simulated second, i.e. the
  share of one core it takes in real time, for the default machine's 3 axes;
- accuracy: every bench metric (tracking, shock, torque, contacts, gap time) of several runs at
  the configured physics rate against the same runs at 20 times that rate. Peak metrics (a
  shock's or a jerk's peak, a count of contacts) are sensitive to timing itself: the fine runs
  are repeated with the bus latency 1 µs shorter and longer and on a grid twice finer still, and
  a metric is within if its difference is at most 1 %, its quantum, or the reference's own
  spread over those three (which no integrator on the coarser grid can be asked to beat).

Figures and ratios only; nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, os.environ.get("LASHGATE_TREE", str(ROOT)))  # --baseline runs the speed part in an old tree

from gateway.bench.metrics import score  # noqa: E402
from gateway.bench.simulate import simulate, zero_play  # noqa: E402
from gateway.bench.variants import with_controller  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from gateway.runners.lockstep import LinkModel  # noqa: E402
from timing import time_spent_in  # noqa: E402

FINER = 20
# (preset, axis, controller from the preset's [controllers] or None for the axis' own)
CASES = [("motion-base-3dof", "front", None), ("motion-base-3dof", "front", "pid"),
         ("motion-base-3dof", "rear_left", "fuzzy_inverse"), ("ensica-bench", "bar", None),
         ("tue-dct-2006", None, None)]
# a metric's difference below its quantum is not an error (encoder count, contact count)
QUANTA = {"contacts": 1.0, "time_in_gap": 2e-3}
NUDGE = 1e-6  # s, the bus latency's change that measures a metric's sensitivity to timing


def speed(seconds: float) -> dict:
    from emulator.core import EmulatorCore

    cfg = load_preset("motion-base-3dof")
    simulate(cfg, 0.1)  # compile or load the kernel first
    t0 = time.perf_counter()
    with time_spent_in(EmulatorCore, ("on_frame", "on_tick"), time.process_time) as cpu:
        simulate(cfg, seconds)
    wall = time.perf_counter() - t0
    return {"axis_seconds_per_wall_second": seconds * len(cfg.axes) / wall,
            "emulator_core_share_in_real_time": cpu[0] / seconds, "wall_s": wall}


def one_axis(cfg, axis):
    if axis is None:
        return cfg
    return dataclasses.replace(cfg, axes={axis: cfg.axes[axis]})


def accuracy(seconds: float) -> list[dict]:
    rows = []
    for preset, axis, controller in CASES:
        base = one_axis(load_preset(preset), axis)
        if controller is not None:
            base = with_controller(base, base.controllers[controller])
        name = next(iter(base.axes))
        out = {}
        fine = dataclasses.replace(base, physics_hz=base.physics_hz * FINER)
        nominal = LinkModel()
        runs = (("grid", base, nominal), ("fine", fine, nominal),
                ("earlier", fine, dataclasses.replace(nominal, latency=nominal.latency - NUDGE)),
                ("later", fine, dataclasses.replace(nominal, latency=nominal.latency + NUDGE)),
                ("finer", dataclasses.replace(base, physics_hz=base.physics_hz * FINER * 2), nominal))
        for label, cfg, link in runs:
            tr = simulate(cfg, seconds, link=link)[name]
            twin = simulate(zero_play(cfg), seconds, link=link)[name]
            out[label] = score(tr, twin, start=2.0)
        diffs = {}
        for k, ref in out["fine"].items():
            got = out["grid"][k]
            if not (isinstance(ref, float) or isinstance(ref, int)) or not math.isfinite(ref):
                continue
            err = abs(got - ref)
            quantum = QUANTA.get(k, 0.0)
            spread = max(abs(out[other][k] - ref) for other in ("earlier", "later", "finer"))
            diffs[k] = {"grid": got, "fine": ref, "relative": err / abs(ref) if ref else (0.0 if err == 0 else math.inf),
                        "spread": spread / abs(ref) if ref else (0.0 if spread == 0 else math.inf),
                        "within_1_percent": err <= max(0.01 * abs(ref), quantum) + 1e-12,
                        "within": err <= max(0.01 * abs(ref), quantum, spread) + 1e-12}
        rows.append({"case": f"{preset}/{name}" + (f" {controller}" if controller else ""),
                     "physics_hz": base.physics_hz, "metrics": diffs})
    return rows


def baseline(rev: str, seconds: float) -> dict:
    tree = Path(f"/tmp/lashgate-baseline-{rev}")
    if not tree.exists():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(tree), rev], check=True,
                       capture_output=True)
    env = {**os.environ, "LASHGATE_TREE": str(tree), "PYTHONPATH": str(tree)}
    out = subprocess.run([sys.executable, __file__, "--speed-only", "--seconds", str(seconds)], env=env,
                         capture_output=True, text=True, check=True, cwd=tree)
    return json.loads(out.stdout)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--json", dest="as_json", action="store_true", help="print the figures as JSON")
    ap.add_argument("--baseline", metavar="REV", default=None,
                    help="also measure the speed of this git revision (a worktree under /tmp)")
    ap.add_argument("--speed-only", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.speed_only:
        print(json.dumps(speed(args.seconds)))
        return 0
    compiled = speed(args.seconds)
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    python = json.loads(subprocess.run([sys.executable, __file__, "--speed-only", "--seconds", str(args.seconds)],
                                       env=env, capture_output=True, text=True, check=True).stdout)
    runs = {"compiled": compiled, "python": python}
    if args.baseline:
        runs[f"revision {args.baseline}"] = baseline(args.baseline, args.seconds)
    rows = accuracy(args.seconds)
    doc = {"speed": runs, "accuracy": rows}
    if args.as_json:
        print(json.dumps(doc, indent=2))
        return 0
    print(f"lock-step, default machine, {args.seconds:g} s simulated:")
    for label, s in runs.items():
        print(f"  {label:18s} {s['axis_seconds_per_wall_second']:6.1f} simulated axis-s per wall s "
              f"({compiled['axis_seconds_per_wall_second'] / s['axis_seconds_per_wall_second']:.2f}x slower than "
              f"compiled); emulator core {s['emulator_core_share_in_real_time'] * 100:5.1f} % of a core in real time")
    print(f"\naccuracy: each metric on the emulator's grid against a {FINER}x finer one (scored after 2 s);"
          f"\n  'spread' is the reference's own change when the bus latency moves by {NUDGE * 1e6:g} us"
          f" and on a grid {2 * FINER}x finer")
    worst = 0.0
    for r in rows:
        rel = max((v["relative"] for k, v in r["metrics"].items() if k not in QUANTA), default=0.0)
        worst = max(worst, rel)
        loose = {k: v for k, v in r["metrics"].items() if not v["within_1_percent"]}
        print(f"  {r['case']:40s} {r['physics_hz']:g} Hz: largest relative difference {rel * 100:6.2f} %")
        for k, v in loose.items():
            verdict = "within its spread" if v["within"] else "BEYOND its spread"
            print(f"      {k:24s} {v['grid']:.4g} vs {v['fine']:.4g} ({v['relative'] * 100:.2f} %; "
                  f"spread {v['spread'] * 100:.2f} %: {verdict})")
    beyond = [(r["case"], k) for r in rows for k, v in r["metrics"].items() if not v["within"]]
    print(f"  worst {worst * 100:.2f} %; beyond both 1 % and its spread: "
          + (", ".join(f"{c} {k}" for c, k in beyond) if beyond else "none"))
    return 0


if __name__ == "__main__":
    sys.exit(main())
