"""The gateway core's CPU time per axis-cycle, this checkout against another revision, in one run.

    python benchmarks/gateway_cpu.py [--against REV] [--seconds 3] [--runs 5] [--rounds 2]

Each side runs the default machine in lock-step with the built-in emulator; the gateway core's
calls (on_tick, on_frame, and after_tick where the revision has it) are timed with the process
clock, the best of `runs` runs of `seconds` simulated seconds. The process clock is a system call
(about 0.8 µs on a virtual machine) and each timed call reads it twice: what the timing counts for
a method that does nothing (timing.timer_cost) is taken off every timed call, and the figure as
timed is printed beside. REV (default HEAD~1) is checked out into a temporary git worktree; the two
sides take turns, `rounds` times, each in its own process, so both see the same machine. Prints µs
per axis-cycle (the gateway's, and the whole lock-step's, emulator and bus included) and the ratio
of this checkout to REV. Figures only; nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from revision import ROOT, RevisionError, checked_out  # benchmarks/revision.py

MEASURE = r"""
import json, math, sys, time
root = sys.argv[1]
sys.path[:0] = [root, sys.argv[4]]  # the revision's gateway, this checkout's timing helper
from gateway.bench.simulate import simulate
from gateway.config import load_preset
from gateway.core import GatewayCore
from timing import time_spent_in, timer_cost
seconds, runs = float(sys.argv[2]), int(sys.argv[3])
cfg = load_preset("motion-base-3dof")
simulate(cfg, 0.3)  # warm up (and load the emulator's compiled physics)
total = gateway = net = math.inf
methods = tuple(n for n in ("on_tick", "on_frame", "after_tick") if hasattr(GatewayCore, n))  # after_tick: since 288a9e9
cost = timer_cost(time.process_time)  # what the timing adds to each call it times
for _ in range(runs):
    with time_spent_in(GatewayCore, methods, time.process_time) as spent:
        t0 = time.process_time()
        simulate(cfg, seconds)
        total = min(total, time.process_time() - t0 - spent[1] * cost)
    gateway = min(gateway, spent[0])
    net = min(net, spent[0] - spent[1] * cost)
    timed = spent[1]
axis_cycles = seconds * cfg.cycle_hz * len(cfg.axes)
print(json.dumps({"gateway_us": net / axis_cycles * 1e6, "timed_us": gateway / axis_cycles * 1e6,
                  "total_us": total / axis_cycles * 1e6, "timer_cost_us": cost * 1e6,
                  "timed_per_axis_cycle": timed / axis_cycles}))
"""


def measure(root: Path, seconds: float, runs: int) -> dict:
    out = subprocess.run([sys.executable, "-c", MEASURE, str(root), str(seconds), str(runs), str(ROOT / "benchmarks")],
                         capture_output=True, text=True, check=True, cwd=root)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--against", default="HEAD~1", help="the revision to compare with (default HEAD~1)")
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    ap.add_argument("--runs", type=int, default=5, help="runs per measurement (the best counts)")
    ap.add_argument("--rounds", type=int, default=2, help="times each side is measured, in turn")
    args = ap.parse_args()
    figures: dict[str, list[dict]] = {"baseline": [], "this": []}
    try:
        with checked_out(args.against) as base:
            for r in range(args.rounds):
                for side, root in (("baseline", base), ("this", ROOT)):
                    figures[side].append(measure(root, args.seconds, args.runs))
                    print(f"round {r + 1}/{args.rounds}: {side:8s} gateway {figures[side][-1]['gateway_us']:6.1f} µs, "
                          f"lock-step {figures[side][-1]['total_us']:6.1f} µs per axis-cycle", file=sys.stderr)
    except RevisionError as exc:
        print(f"gateway_cpu: {exc}", file=sys.stderr)
        return 2
    keys = ("gateway_us", "timed_us", "total_us", "timer_cost_us")
    best = {side: {k: min(f[k] for f in runs) for k in keys} for side, runs in figures.items()}
    for side, label in (("baseline", args.against), ("this", "this checkout")):
        b = best[side]
        print(f"{label:14s} gateway core {b['gateway_us']:6.1f} µs per axis-cycle ({b['timed_us']:.1f} as timed, "
              f"{figures[side][0]['timed_per_axis_cycle']:.2f} timed calls at {b['timer_cost_us']:.2f} µs each), "
              f"whole lock-step {b['total_us']:6.1f} µs")
    print(f"this / {args.against}: gateway {best['this']['gateway_us'] / best['baseline']['gateway_us']:.3f}x "
          f"({best['this']['timed_us'] / best['baseline']['timed_us']:.3f}x as timed), "
          f"lock-step {best['this']['total_us'] / best['baseline']['total_us']:.3f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
