"""`lashgate identify` on the emulator over plants its model does not match: the play from the motor
side and from the load encoder, the rough stiffness and inertias, and the load's Coulomb friction
(from the step of the loop's torque on meeting the flank), each against the truth.

    python benchmarks/identify_grid.py [--jobs 2] [--json]

The gateway believes the default machine's front axis; the emulator's plant has 0.5x, 1x and 2x
the play and, per play, the identify grid's models (stiffness ±20 % with inertias ∓20 %) and
plants further off: load friction x0.3 and x3, motor friction x0.3 and x2, load damping x5,
load inertia x2, stiffness x0.5 and x2. Prints a row per case and the median and worst error of
each figure. Figures only; nothing here asserts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from emulator.core import EmulatorCore  # noqa: E402
from gateway.bench.scenarios.identify import plant_off  # noqa: E402
from gateway.bench.variants import map_axes, with_shaft  # noqa: E402
from gateway.config import load_preset  # noqa: E402
from gateway.identify.estimate import IdentificationError  # noqa: E402
from gateway.identify.routine import Identification  # noqa: E402
from gateway.runners.lockstep import LockStep  # noqa: E402

AXIS = "front"
PLAYS = (0.5, 1.0, 2.0)


def _plant(cfg, **changes):
    return map_axes(cfg, lambda a: dataclasses.replace(a, plant=dataclasses.replace(a.plant, **changes)))


def _shaft(cfg, **changes):
    return map_axes(cfg, lambda a: dataclasses.replace(a, plant=dataclasses.replace(
        a.plant, shaft=dataclasses.replace(a.plant.shaft, **changes))))


def cases():
    p = load_preset("motion-base-3dof").axes[AXIS].plant
    return {
        "model": lambda c: c,
        "stiffness +20 %, inertias -20 %": lambda c: plant_off(c, 1.2, 0.8),
        "stiffness -20 %, inertias +20 %": lambda c: plant_off(c, 0.8, 1.2),
        "load friction x0.3": lambda c: _plant(c, load_coulomb=0.3 * p.load_coulomb),
        "load friction x3": lambda c: _plant(c, load_coulomb=3 * p.load_coulomb),
        "motor friction x0.3": lambda c: _plant(c, motor_coulomb=0.3 * p.motor_coulomb),
        "motor friction x2": lambda c: _plant(c, motor_coulomb=2 * p.motor_coulomb),
        "load damping x5": lambda c: _plant(c, load_viscous=5 * p.load_viscous),
        "load inertia x2": lambda c: _plant(c, load_inertia=2 * p.load_inertia),
        "stiffness x0.5": lambda c: _shaft(c, stiffness=0.5 * p.shaft.stiffness),
        "stiffness x2": lambda c: _shaft(c, stiffness=2 * p.shaft.stiffness),
    }


def identified(base, truth) -> dict:
    """`lashgate identify` of AXIS on the machine `base` (what the gateway believes) against an
    emulator whose plant is `truth` (a PlantConfig); the estimate's figures."""
    idn = Identification(base, AXIS)
    a = idn.cfg.axes[AXIS]
    em = EmulatorCore(dataclasses.replace(idn.cfg, axes={AXIS: dataclasses.replace(a, plant=truth)}))
    period = 1.0 / base.cycle_hz
    runner = LockStep()
    runner.add(idn, period)
    runner.add(em, period, phase=period / 2)
    runner.run_until(idn.settings.excitation.duration + 2.0)
    return idn.result()


def one(job: tuple[float, str]) -> dict:
    factor, name = job
    base = load_preset("motion-base-3dof")
    nominal = base.axes[AXIS].plant.shaft.backlash
    truth = cases()[name](with_shaft(base, backlash=nominal * factor)).axes[AXIS].plant
    row = {"play_factor": factor, "plant": name, "true_play": truth.shaft.backlash}
    try:
        r = identified(base, truth)
    except IdentificationError as exc:
        return {**row, "error": str(exc)}
    true = truth.shaft.backlash
    motor, load, j = r["motor_side"], r.get("load_encoder", {}), r["inertia"]
    row.update(motor_play_error=motor["play"] / true - 1.0 if "play" in motor else None,
               load_play_error=load["play"] / true - 1.0 if load else None,
               stiffness_error=load["stiffness"] / truth.shaft.stiffness - 1.0 if load.get("stiffness") else None,
               motor_inertia_error=j["motor_inertia"] / truth.motor_inertia - 1.0,
               load_inertia_error=j["load_inertia"] / truth.load_inertia - 1.0,
               load_friction_error=(motor["load_coulomb"] / truth.load_coulomb - 1.0
                                    if "load_coulomb" in motor and truth.load_coulomb > 0.0 else None))
    return row


GRID = ("model", "stiffness +20 %, inertias -20 %", "stiffness -20 %, inertias +20 %")  # the identify scenario's
FIGURES = ("motor_play_error", "load_play_error", "stiffness_error", "motor_inertia_error", "load_inertia_error",
           "load_friction_error")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    ap.add_argument("--json", action="store_true", help="print the rows and the summary as JSON")
    args = ap.parse_args()
    jobs = [(f, name) for f in PLAYS for name in cases()]
    rows = []
    with ProcessPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for i, row in enumerate(pool.map(one, jobs), 1):
            rows.append(row)
            print(f"[{i}/{len(jobs)}] {row['play_factor']:g}x {row['plant']}", file=sys.stderr, flush=True)
    summary = {}
    for key in FIGURES:
        values = [abs(r[key]) for r in rows if r.get(key) is not None]
        grid = [abs(r[key]) for r in rows if r.get(key) is not None and r["plant"] in GRID]
        summary[key] = {"median": statistics.median(values) if values else None, "worst": max(values, default=None),
                        "worst_on_the_identify_grid": max(grid, default=None), "cases": len(values)}
    failed = [r for r in rows if "error" in r]
    if args.json:
        print(json.dumps({"rows": rows, "summary": summary}, indent=2))
        return 0
    pct = lambda v: "   –  " if v is None else f"{v:+6.1%}"  # noqa: E731
    print(f"{'play':>4}  {'plant':32s} {'motor':>7} {'load':>7} {'ks':>7} {'Jm':>7} {'Jl':>7} {'Fl':>7}")
    for r in rows:
        if "error" in r:
            print(f"{r['play_factor']:4g}x {r['plant']:32s} failed: {r['error']}")
            continue
        print(f"{r['play_factor']:4g}x {r['plant']:32s} " + " ".join(f"{pct(r[k]):>7}" for k in FIGURES))
    for key, s in summary.items():
        if s["worst"] is not None:
            print(f"{key}: median {s['median']:.1%}, worst {s['worst']:.1%} over {s['cases']} cases "
                  f"(identify grid: worst {s['worst_on_the_identify_grid']:.1%})")
    if failed:
        print(f"{len(failed)} case(s) refused")
    return 0


if __name__ == "__main__":
    sys.exit(main())
