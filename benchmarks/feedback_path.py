"""The gateway core's work from a drive's frame in to its COMMAND out, with and without after_tick.

With after_tick the cycle's work that needs no feedback is done just after its SYNC; without it
(a no-op in its place) all of it is done when the feedback comes. Both in one run:

    python benchmarks/feedback_path.py [--seconds 3] [--runs 5] [--preset motion-base-3dof]

The default machine runs in lock-step with the built-in emulator; the gateway core's calls are
timed with the thread clock: on_frame calls that answer with a COMMAND (the path a FEEDBACK waits
on), the other on_frame calls, on_tick and after_tick. The two sides take turns `runs` times; the
best run of each counts. Prints µs per axis-cycle and the ratio of the prepared path to the
unprepared one. Figures only; nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import math
import sys
import time

from gateway.bench.simulate import simulate
from gateway.config import ConfigError, load_preset
from gateway.core import GatewayCore
from timing import time_spent_in  # benchmarks/timing.py

PARTS = ("answering", "other frames", "on_tick", "after_tick")


def measure(cfg, seconds: float, prepared: bool) -> dict[str, float]:
    """µs per axis-cycle in each part; prepared False: a no-op in after_tick's place."""
    spent = dict.fromkeys(PARTS, 0.0)
    on_frame, after_tick = GatewayCore.on_frame, GatewayCore.after_tick
    clock = time.thread_time

    def timed_frame(self, frame, t):  # split by what the call returned: time_spent_in cannot
        c0 = clock()
        out = on_frame(self, frame, t)
        spent["answering" if out else "other frames"] += clock() - c0
        return out

    GatewayCore.on_frame = timed_frame
    if not prepared:
        GatewayCore.after_tick = lambda self: None
    try:
        with time_spent_in(GatewayCore, ("on_tick",), clock) as ticks, \
                time_spent_in(GatewayCore, ("after_tick",), clock) as after:
            simulate(cfg, seconds)
    finally:
        GatewayCore.on_frame, GatewayCore.after_tick = on_frame, after_tick
    spent["on_tick"], spent["after_tick"] = ticks[0], after[0]
    axis_cycles = seconds * cfg.cycle_hz * len(cfg.axes)
    return {k: v / axis_cycles * 1e6 for k, v in spent.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=3.0, help="simulated seconds per run")
    ap.add_argument("--runs", type=int, default=5, help="runs of each side (the best counts)")
    ap.add_argument("--preset", default="motion-base-3dof", help="the machine (a preset name)")
    args = ap.parse_args()
    if args.runs < 1 or args.seconds <= 0.0:
        ap.error("--runs must be at least 1 and --seconds above 0")
    try:
        cfg = load_preset(args.preset)
    except ConfigError as exc:
        print(f"feedback_path: {exc}", file=sys.stderr)
        return 2
    simulate(cfg, 0.3)  # warm up (and load the emulator's compiled physics)
    best = {side: dict.fromkeys(PARTS, math.inf) for side in ("without", "with")}
    for r in range(args.runs):
        for side in ("without", "with"):
            got = measure(cfg, args.seconds, side == "with")
            best[side] = {k: min(best[side][k], got[k]) for k in PARTS}
        print(f"run {r + 1}/{args.runs}: answering {best['without']['answering']:.1f} µs without, "
              f"{best['with']['answering']:.1f} µs with", flush=True)
    print(f"{cfg.name}, {len(cfg.axes)} axes at {cfg.cycle_hz:g} Hz, µs of gateway core per axis-cycle (best of {args.runs}):")
    print(f"{'':32s}{'without after_tick':>20s}{'with':>10s}")
    for k in PARTS:
        print(f"{k:32s}{best['without'][k]:20.1f}{best['with'][k]:10.1f}")
    total = {side: sum(best[side].values()) for side in best}
    print(f"{'total':32s}{total['without']:20.1f}{total['with']:10.1f}")
    print(f"feedback-to-command work, with / without: {best['with']['answering'] / best['without']['answering']:.3f}x; "
          f"the whole core: {total['with'] / total['without']:.3f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
