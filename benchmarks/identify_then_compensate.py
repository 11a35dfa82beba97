"""What an identification is worth to the compensator: the default torque inverse on plants its
model does not match, with the model it was given, with the model `lashgate identify` measured
on that plant, and with the plant's true model, beside PID.

    python benchmarks/identify_then_compensate.py [--json]

The bench cue (ensica-balanced, 10 s, scored after 2 s) on the front axis. Per plant: the load's
tracking error (rms), seat shock (peak, m/s²) and torque (rms). Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from gateway.bench.compare import compare, metric  # noqa: E402
from gateway.bench.scenarios.ensica import AXIS, balanced_axis  # noqa: E402
from gateway.bench.scenarios.identify import plant_off  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from identify_grid import identified  # noqa: E402

PLANTS = {"stiffness -20 %, inertias +20 %": (0.8, 1.2), "stiffness +20 %, inertias -20 %": (1.2, 0.8),
          "inertias +30 %": (1.0, 1.3)}
FIGURES = {"rms_error": ("tracking mrad", 1e3), "seat_shock_peak": ("shock m/s²", 1.0), "torque_rms": ("torque N·m", 1.0)}


def with_model(ti, **model):
    return dataclasses.replace(ti, model=dataclasses.replace(ti.model, **model))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    base, machine = balanced_axis(), load_preset("motion-base-3dof")
    ti = base.controllers["torque_inverse"]
    doc = {}
    for name, (ks, j) in PLANTS.items():
        print(f"{name}: identifying, then 4 controllers", file=sys.stderr, flush=True)
        truth = plant_off(base, ks, j)
        r = identified(machine, plant_off(machine, ks, j).axes[AXIS].plant)
        measured = with_model(dataclasses.replace(ti, play=r["load_encoder"]["play"]),
                              motor_inertia=r["inertia"]["motor_inertia"], load_inertia=r["inertia"]["load_inertia"],
                              stiffness=r["load_encoder"]["stiffness"])
        true = with_model(ti, motor_inertia=ti.model.motor_inertia * j, load_inertia=ti.model.load_inertia * j,
                          stiffness=ti.model.stiffness * ks)
        controllers = {"pid": base.controllers["pid"], "the given model": ti, "the identified model": measured,
                       "the true model": true}
        runs, _ = compare(truth, AXIS, controllers, 10.0, start=2.0)
        doc[name] = {c: {k: metric(runs, c, k) for k in FIGURES} for c in controllers}
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    for name, rows in doc.items():
        print(name)
        print(f"  {'controller':22s} " + " ".join(f"{label:>14s}" for label, _ in FIGURES.values()))
        for c, m in rows.items():
            print(f"  {c:22s} " + " ".join(f"{m[k] * scale:14.3f}" for k, (_, scale) in FIGURES.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
