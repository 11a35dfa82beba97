"""What an identification is worth to the compensator: the default torque inverse on plants its
model does not match, with the model it was given, with the model `lashgate identify` measured
on that plant (what its fragment sets: the play, the inertias, the stiffness and the load's
friction; and the same with the friction left as configured), and with the plant's true model,
beside PID.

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
from gateway.bench.variants import map_axes  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from identify_grid import identified  # noqa: E402

PLANTS = {"stiffness -20 %, inertias +20 %": (0.8, 1.2, 1.0), "stiffness +20 %, inertias -20 %": (1.2, 0.8, 1.0),
          "inertias +30 %": (1.0, 1.3, 1.0), "load friction x0.3": (1.0, 1.0, 0.3), "load friction x3": (1.0, 1.0, 3.0)}
# (stiffness, inertias, the load's Coulomb friction): factors on the plant
FIGURES = {"rms_error": ("tracking mrad", 1e3), "seat_shock_peak": ("shock m/s²", 1.0), "torque_rms": ("torque N·m", 1.0)}


def plant(cfg, ks: float, j: float, friction: float):
    def change(a):
        return dataclasses.replace(a, plant=dataclasses.replace(a.plant, load_coulomb=a.plant.load_coulomb * friction))
    return map_axes(plant_off(cfg, ks, j), change)


def with_model(ti, **model):
    return dataclasses.replace(ti, model=dataclasses.replace(ti.model, **model))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    args = ap.parse_args()
    base, machine = balanced_axis(), load_preset("motion-base-3dof")
    ti = base.controllers["torque_inverse"]
    doc = {}
    for name, (ks, j, friction) in PLANTS.items():
        print(f"{name}: identifying, then 5 controllers", file=sys.stderr, flush=True)
        truth = plant(base, ks, j, friction)
        r = identified(machine, plant(machine, ks, j, friction).axes[AXIS].plant)
        mechanics = with_model(dataclasses.replace(ti, play=r["load_encoder"]["play"]),
                               motor_inertia=r["inertia"]["motor_inertia"], load_inertia=r["inertia"]["load_inertia"],
                               stiffness=r["load_encoder"]["stiffness"])
        measured = with_model(mechanics, load_coulomb=r["motor_side"]["load_coulomb"])
        true = with_model(ti, motor_inertia=ti.model.motor_inertia * j, load_inertia=ti.model.load_inertia * j,
                          stiffness=ti.model.stiffness * ks, load_coulomb=ti.model.load_coulomb * friction)
        controllers = {"pid": base.controllers["pid"], "the given model": ti, "the identified model": measured,
                       "identified, given friction": mechanics, "the true model": true}
        runs, _ = compare(truth, AXIS, controllers, 10.0, start=2.0)
        doc[name] = {c: {k: metric(runs, c, k) for k in FIGURES} for c in controllers}
    if args.json:
        print(json.dumps(doc, indent=2))
        return 0
    for name, rows in doc.items():
        print(name)
        print(f"  {'controller':26s} " + " ".join(f"{label:>14s}" for label, _ in FIGURES.values()))
        for c, m in rows.items():
            print(f"  {c:26s} " + " ".join(f"{m[k] * scale:14.3f}" for k, (_, scale) in FIGURES.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
