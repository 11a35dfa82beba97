"""The cyclic path's cost per frame on each drive profile: the gateway core's CPU time per frame
it takes or sends, native against CiA 402, on the same machine and cue.

    python benchmarks/profile_cost.py [--seconds 10]

Each profile's preset runs in lock-step with the built-in emulator; the gateway core's calls
(on_tick, on_frame) are timed with the process clock. Prints µs per frame and the ratio of each
profile to the native one (goal: CiA 402 within 1.2x). Figures only; nothing here asserts a time.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.bench.simulate import simulate  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from gateway.core import GatewayCore  # noqa: E402
from timing import time_spent_in  # noqa: E402

PRESETS = {"native": "motion-base-3dof", "cia402": "motion-base-3dof-cia402"}


def cost(preset: str, seconds: float) -> tuple[float, int]:
    cfg = load_preset(preset)
    simulate(cfg, 0.2)  # warm up
    with time_spent_in(GatewayCore, ("on_tick", "on_frame", "after_tick")) as spent:
        simulate(cfg, seconds)
    per_cycle = 1 + 3 * len(cfg.axes)  # SYNC, and each axis' command and two feedback frames
    frames = int(seconds * cfg.cycle_hz) * per_cycle
    return spent[0], frames


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per profile")
    args = ap.parse_args()
    figures = {}
    for profile, preset in PRESETS.items():
        spent, frames = cost(preset, args.seconds)
        figures[profile] = spent / frames * 1e6
        print(f"{profile:8s} ({preset}): {figures[profile]:6.2f} µs of the gateway core per frame "
              f"({frames} frames, {spent:.2f} s)")
    for profile, us in figures.items():
        print(f"{profile:8s} / native: {us / figures['native']:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
