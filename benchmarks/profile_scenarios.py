"""Every paper scenario of the bench on each drive profile, side by side: the same figures within
the profile's own cycle of delay (CiA 402: the RPDO waits for the next SYNC) and torque quantum.

    python benchmarks/profile_scenarios.py [--profiles native,cia402]

For each scenario and controller (on the plant with play), rms error, shock and rms torque on
each profile, and the largest ratio to the native figure. Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import gateway.bench.scenarios  # noqa: E402,F401  (registers the scenarios)
from gateway.bench.scenario import SCENARIOS  # noqa: E402
from gateway.bench.variants import bench_profile  # noqa: E402

PAPER = ("ensica-balanced", "ensica-underbalanced", "friction-axis", "tue-models", "tue-sine",
         "tue-soft-switching", "tue-torque-observer")
FIGURES = ("rms_error", "shock_peak", "torque_rms")


def figures(name: str, profile: str) -> dict:
    with bench_profile(profile):
        runs = SCENARIOS[name].run(lambda text: None)["runs"]
    out = {}
    for r in runs:
        if r["plant"] == "backlash":
            key = r["controller"] + "".join(f", {k}={v}" for k, v in r.items()
                                           if k not in ("controller", "plant", "metrics"))
            out[key] = {f: r["metrics"].get(f) for f in FIGURES}
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profiles", default="native,cia402", help="comma-separated drive profiles (native first)")
    args = ap.parse_args()
    profiles = args.profiles.split(",")
    for name in PAPER:
        results = {p: figures(name, p) for p in profiles}
        base = results[profiles[0]]
        print(f"\n{name}")
        worst = 1.0
        for key, m in base.items():
            cells = []
            for p in profiles[1:]:
                other = results[p].get(key)
                if other is None:
                    continue
                ratios = [other[f] / m[f] for f in FIGURES if m[f] and other[f] is not None]
                worst = max([worst] + [max(r, 1 / r) for r in ratios if r > 0])
                cells.append(f"{p}: " + " ".join(f"{r:5.2f}" for r in ratios))
            print(f"  {key:40s} rms {m['rms_error']:.4g} shock {m['shock_peak'] or 0:.4g} torque "
                  f"{m['torque_rms']:.4g}   ratios rms/shock/torque  " + "  ".join(cells))
        print(f"  largest ratio (either way) {worst:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
