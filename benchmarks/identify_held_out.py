"""The adaptive inverses' play from the load encoder on every play and model of the held-out motions.

    python benchmarks/identify_held_out.py [--seed 1] [--workers N] [--json]

`lashgate bench identify` runs each held-out motion (the case library drawn with --seed) with one
play and one model mismatch. Here every motion runs with every play (x0.5, x1, x2 of nominal) and
every model (nominal, stiffness +20 % with inertias -20 %, and the reverse), for both adaptive
inverses, each run as long as its motion. Prints per inverse the median, the 90th percentile and the
worst |estimate error| over the runs where a flank was loaded, how many are over the 5 % tolerance,
and how many kept the configured play (no flank loaded: a slow tilt under the fuzzy inverse).
Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.bench.motions import library  # noqa: E402
from gateway.bench.scenarios import identify  # noqa: E402
from gateway.bench.variants import with_shaft  # noqa: E402

INVERSES = identify.INVERSES
TOLERANCE = identify.TOLERANCE["load"]


def one(job: tuple[int, int, float, str, str]) -> dict:
    seed, index, factor, mismatch, inverse = job
    base = identify.balanced_axis()
    nominal = base.axes[identify.AXIS].plant.shaft.backlash
    motion = library(nominal, seed)[index]
    cfg = identify.plant_off(with_shaft(base, backlash=nominal * factor), *identify.MISMATCH[mismatch])
    _, m = identify._one(cfg, inverse, "load", motion.duration, motion=motion)
    return {"motion": motion.name, "play_factor": factor, "mismatch": mismatch, "controller": inverse,
            "estimate_error": m["estimate_error"], "kept_configured": m["backlash_estimate"] == nominal}


def summary(runs: list[dict], inverse: str) -> dict:
    mine = [r for r in runs if r["controller"] == inverse]
    learnt = sorted(abs(r["estimate_error"]) for r in mine if not r["kept_configured"])
    worst = max((r for r in mine if not r["kept_configured"]), key=lambda r: abs(r["estimate_error"]), default=None)
    return {"runs": len(mine), "learnt": len(learnt), "kept_configured_play": len(mine) - len(learnt),
            "median": statistics.median(learnt) if learnt else None,
            "p90": learnt[int(0.9 * (len(learnt) - 1))] if learnt else None,
            "worst": learnt[-1] if learnt else None, "over_tolerance": sum(e > TOLERANCE for e in learnt),
            "worst_case": worst and {k: worst[k] for k in ("motion", "play_factor", "mismatch")}}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=identify.HELD_OUT_SEED,
                    help=f"the library's seed (default {identify.HELD_OUT_SEED}, the identify bench's held-out motions)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes (default: every core)")
    ap.add_argument("--json", action="store_true", help="print every run and the summaries as JSON")
    args = ap.parse_args()
    if args.seed < 1 or args.workers < 1:
        ap.error("--seed and --workers must be at least 1 (seed 0 is the canonical library the tuning used)")
    nominal = identify.balanced_axis().axes[identify.AXIS].plant.shaft.backlash
    count = len(library(nominal, args.seed))
    jobs = [(args.seed, i, f, m, inv) for i in range(count) for f in identify.PLAYS
            for m in identify.MISMATCH for inv in INVERSES]
    runs = []
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        for n, run in enumerate(pool.map(one, jobs), 1):
            runs.append(run)
            print(f"\r[{n}/{len(jobs)}] runs", end="", file=sys.stderr, flush=True)
    print(file=sys.stderr)
    summaries = {inv: summary(runs, inv) for inv in INVERSES}
    if args.json:
        print(json.dumps({"seed": args.seed, "runs": runs, "summary": summaries}, indent=2))
        return 0
    print(f"{count} held-out motions (seed {args.seed}) x {len(identify.PLAYS)} plays x {len(identify.MISMATCH)} models")
    for inv, s in summaries.items():
        if s["learnt"] == 0:
            print(f"{inv}: loaded no flank in any of {s['runs']} runs")
            continue
        w = s["worst_case"]
        print(f"{inv}: |error| median {s['median']:.1%}, p90 {s['p90']:.1%}, worst {s['worst']:.1%} "
              f"({w['motion']}, play x{w['play_factor']:g}, {w['mismatch']}); over {TOLERANCE:.0%}: "
              f"{s['over_tolerance']} of {s['learnt']}; kept the configured play in {s['kept_configured_play']}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
