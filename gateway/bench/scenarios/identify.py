"""identify: the adaptive inverses' play estimates over time on the default machine's front axis,
for an unknown play of 0.5x, 1x and 2x nominal, with the compensator's stiffness and inertia
off by ±20 %, learning from the load encoder or from the motor side only. Every estimate starts
at the nominal play. Two 60 s runs (nominal mismatch, both sensors) show whether it drifts with
the encoders' quantisation and a jittery bus as noise. Then the load-encoder estimate on motions
the grid does not use (the case library drawn with another seed), each with another play and
mismatch: where a motion never loads a flank (slow tilts) the estimate keeps the configured play,
and those runs are counted apart.
"""

from __future__ import annotations

import dataclasses
import statistics

from gateway.bench.compare import estimate_metrics
from gateway.bench.motions import MotionSource, library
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


HELD_OUT_SEED = 1


def _one(cfg, inverse: str, sensor: str, duration: float, link: LinkModel = LinkModel(), motion=None):
    controller = with_sensor(cfg.controllers[inverse], sensor)
    tr = simulate(with_controller(cfg, controller), duration, link,
                  motion=MotionSource(motion) if motion is not None else None)[AXIS]
    true_play = cfg.axes[AXIS].plant.shaft.backlash
    return tr, estimate_metrics(tr, true_play, TOLERANCE[sensor])


def _run(progress) -> dict:
    base = balanced_axis()
    nominal = base.axes[AXIS].plant.shaft.backlash
    runs, traces = [], {}
    held_out = library(nominal, HELD_OUT_SEED)
    off_models = [label for label in MISMATCH if label != "nominal"]
    total = len(PLAYS) * len(MISMATCH) * len(INVERSES) * 2 + 2 + len(held_out) * len(INVERSES)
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
    for i, motion in enumerate(held_out):
        factor, label = PLAYS[i % len(PLAYS)], off_models[i % len(off_models)]
        cfg = plant_off(with_shaft(base, backlash=nominal * factor), *MISMATCH[label])
        for inverse in INVERSES:
            n += 1
            progress(f"[{n}/{total}] held out: {motion.name}, play {factor:g}x, {label}, {inverse}, load")
            _, m = _one(cfg, inverse, "load", motion.duration, motion=motion)
            m["kept_configured"] = m["backlash_estimate"] == nominal
            runs.append({"controller": inverse, "plant": "backlash", "sensor": "load", "play_factor": factor,
                         "mismatch": label, "motion": motion.name, "duration": motion.duration, "held_out": True,
                         "metrics": m})
    summary = {}
    for inverse in INVERSES:
        sel = [r["metrics"] for r in runs if r["controller"] == inverse and r.get("held_out")]
        learnt = [abs(m["estimate_error"]) for m in sel if not m["kept_configured"]]
        summary[f"{inverse}/load, held-out motions"] = {
            "worst_estimate_error": max(learnt, default=None),
            "median_estimate_error": statistics.median(learnt) if learnt else None,
            "kept_configured_play": sum(m["kept_configured"] for m in sel),
            "runs": len(sel),
        }
    for inverse in INVERSES:
        for sensor in ("load", "motor"):
            sel = [r["metrics"] for r in runs if r["controller"] == inverse and r["sensor"] == sensor
                   and r["duration"] == DURATION and not r.get("held_out")]
            summary[f"{inverse}/{sensor}"] = {
                "worst_estimate_error": max(abs(m["estimate_error"]) for m in sel),
                "all_within_tolerance": all(abs(m["estimate_error"]) <= TOLERANCE[sensor] for m in sel),
                "worst_reversals_to_settle": max((m["reversals_to_settle"] for m in sel
                                                  if m["reversals_to_settle"] is not None), default=None),
                "never_settled": sum(m["estimate_settle_s"] is None for m in sel),
            }
    return {"scenario": "identify", "description": __doc__.strip().splitlines()[0], "runs": runs,
            "summary": summary, "_traces": traces}


def _text(result: dict) -> str:
    from gateway.cli.common import table as render

    rows = []
    for r in result["runs"]:
        m = r["metrics"]
        where = r.get("motion", "bench cue") + ("" if r["duration"] == DURATION or r.get("held_out")
                                                else f", {r['duration']:g} s, jittery bus")
        settle = "kept the configured play" if m.get("kept_configured") else \
            ("never" if m["estimate_settle_s"] is None else
             f"{m['reversals_to_settle']} reversal{'' if m['reversals_to_settle'] == 1 else 's'}")
        rows.append([r["controller"], r["sensor"], where, f"{r['play_factor']:g}x", r["mismatch"],
                     f"{m['backlash_estimate'] * 1e3:.3f}", f"{m['true_play'] * 1e3:.3f}",
                     f"{m['estimate_error']:+.1%}", settle])
    lines = [render(["controller", "sensor", "motion", "play", "model", "estimate mrad", "true mrad", "error",
                     "settled after"], rows), ""]
    for key, s in result["summary"].items():
        if "held-out" in key:
            worst, median = s["worst_estimate_error"], s["median_estimate_error"]
            lines.append(f"{key}: worst {worst:.1%}, median {median:.1%} where it learnt; kept the configured "
                         f"play in {s['kept_configured_play']} of {s['runs']} (no flank was loaded)"
                         if worst is not None else f"{key}: it learnt on none of {s['runs']} runs")
        else:
            lines.append(f"{key}: worst {s['worst_estimate_error']:.1%}, "
                         f"{'all' if s['all_within_tolerance'] else 'not all'} within tolerance")
    return "\n".join(lines)


def _plot(result: dict, path: str) -> None:
    plot_runs(result, path, title="identify: play estimates d̂± over time (Amara & Bordeneuve-Guibé, Fig. 10)")


scenario("identify", "the adaptive inverses' play estimates: unknown play, mismatched model, load or motor sensor",
         _plot, _text)(_run)
