"""identify: the adaptive inverses' play estimates over time on the default machine's front axis,
for an unknown play of 0.5x, 1x and 2x nominal, with the compensator's stiffness and inertia
off by ±20 %, learning from the load encoder or from the motor side only. Every estimate starts
at the nominal play. Two 60 s runs (nominal mismatch, both sensors) show whether it drifts with
the encoders' quantisation and a jittery bus as noise.
"""

from __future__ import annotations

import dataclasses

from gateway.bench.compare import estimate_metrics
from gateway.bench.plots import plot_runs
from gateway.bench.scenario import scenario
from gateway.bench.scenarios.ensica import AXIS, balanced_axis, with_sensor
from gateway.bench.simulate import simulate
from gateway.bench.variants import map_axes, with_controller, with_shaft
from gateway.runners.lockstep import LinkModel

DURATION = 10.0
LONG = 60.0
PLAYS = (0.5, 1.0, 2.0)
MISMATCH = {"nominal": (1.0, 1.0), "stiff+20%, inertia-20%": (1.2, 0.8), "stiff-20%, inertia+20%": (0.8, 1.2)}
INVERSES = ("torque_inverse", "fuzzy_inverse")
TOLERANCE = {"load": 0.05, "motor": 0.10}
NOISY = LinkModel(latency=50e-6, jitter=100e-6, seed=7)


def plant_off(cfg, stiffness: float, inertia: float):
    """The plant differs from what the compensators assume (their model keeps the nominal values)."""
    def change(a):
        p = a.plant
        shaft = dataclasses.replace(p.shaft, stiffness=p.shaft.stiffness * stiffness)
        return dataclasses.replace(a, plant=dataclasses.replace(
            p, shaft=shaft, motor_inertia=p.motor_inertia * inertia, load_inertia=p.load_inertia * inertia))
    return map_axes(cfg, change)


def _one(cfg, inverse: str, sensor: str, duration: float, link: LinkModel = LinkModel()):
    controller = with_sensor(cfg.controllers[inverse], sensor)
    tr = simulate(with_controller(cfg, controller), duration, link)[AXIS]
    true_play = cfg.axes[AXIS].plant.shaft.backlash
    return tr, estimate_metrics(tr, true_play, TOLERANCE[sensor])


def _run(progress) -> dict:
    base = balanced_axis()
    nominal = base.axes[AXIS].plant.shaft.backlash
    runs, traces = [], {}
    total = len(PLAYS) * len(MISMATCH) * len(INVERSES) * 2 + 2
    n = 0
    for factor in PLAYS:
        for label, (ks, j) in MISMATCH.items():
            cfg = plant_off(with_shaft(base, backlash=nominal * factor), ks, j)
            for inverse in INVERSES:
                for sensor in ("load", "motor"):
                    n += 1
                    progress(f"[{n}/{total}] play {factor:g}x, {label}, {inverse}, {sensor}")
                    tr, m = _one(cfg, inverse, sensor, DURATION)
                    runs.append({"controller": inverse, "plant": "backlash", "sensor": sensor, "play_factor": factor,
                                 "mismatch": label, "duration": DURATION, "metrics": m})
                    if label == "nominal" and inverse == INVERSES[0]:
                        traces[f"{inverse} {sensor}, play {factor:g}x"] = (tr, tr)
    for sensor in ("load", "motor"):
        n += 1
        progress(f"[{n}/{total}] {LONG:g} s drift run, {INVERSES[0]}, {sensor}, jittery bus")
        tr, m = _one(base, INVERSES[0], sensor, LONG, NOISY)
        runs.append({"controller": INVERSES[0], "plant": "backlash", "sensor": sensor, "play_factor": 1.0,
                     "mismatch": "nominal", "duration": LONG, "metrics": m})
    summary = {}
    for inverse in INVERSES:
        for sensor in ("load", "motor"):
            sel = [r["metrics"] for r in runs if r["controller"] == inverse and r["sensor"] == sensor
                   and r["duration"] == DURATION]
            summary[f"{inverse}/{sensor}"] = {
                "worst_estimate_error": max(abs(m["estimate_error"]) for m in sel),
                "all_within_tolerance": all(abs(m["estimate_error"]) <= TOLERANCE[sensor] for m in sel),
                "worst_reversals_to_settle": max((m["reversals_to_settle"] for m in sel
                                                  if m["reversals_to_settle"] is not None), default=None),
                "never_settled": sum(m["estimate_settle_s"] is None for m in sel),
            }
    return {"scenario": "identify", "description": __doc__.strip().splitlines()[0], "runs": runs,
            "summary": summary, "_traces": traces}


def _plot(result: dict, path: str) -> None:
    plot_runs(result, path, title="identify: play estimates d̂± over time (Amara & Bordeneuve-Guibé, Fig. 10)")


scenario("identify", "the adaptive inverses' play estimates: unknown play, mismatched model, load or motor sensor",
         _plot)(_run)
