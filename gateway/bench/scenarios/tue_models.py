"""tue-models: TU/e report §3.1, dead-zone vs physical shaft model at low and high shaft damping.

The report's low-bandwidth PI speed loop (0.75·Kp, Kp 26, Ti 0.2) holds 10 rad/s against a
400 N·m load that is removed at 2 s; the loop then runs through its backlash. At the report's
shaft damping (cs = 1 N·m·s/rad) the two models agree; at high damping (cs = 300, about four
times the critical damping 2·sqrt(ks·Jeq) = 70 of the closed contact) they differ strongly,
because the dead-zone model's damping term acts, and pulls, whenever the gap is closed while the
physical model's gap state relaxes with the time constant cs/ks.
"""

from __future__ import annotations

import numpy as np

from gateway.bench.metrics import score
from gateway.bench.scenario import scenario
from gateway.bench.simulate import simulate, zero_play
from gateway.bench.variants import with_shaft, preset

DURATION = 5.0
DAMPINGS = {"low": 1.0, "high": 300.0}
MODELS = ("dead_zone", "physical")


def _run(progress) -> dict:
    base = preset("tue-dct-2006")
    runs, traces, comparison = [], {}, []
    total, done = len(DAMPINGS) * len(MODELS) * 2, 0
    for level, cs in DAMPINGS.items():
        speeds = {}
        for model in MODELS:
            cfg = with_shaft(base, model=model, damping=cs)
            done += 1
            progress(f"[{done}/{total}] {model} shaft, cs {cs:g}: twin")
            twin = simulate(zero_play(cfg), DURATION)["motor"]
            done += 1
            progress(f"[{done}/{total}] {model} shaft, cs {cs:g}: backlash")
            tr = simulate(cfg, DURATION)["motor"]
            for plant, trace in (("backlash", tr), ("twin", twin)):
                runs.append({"controller": "pi", "plant": plant, "shaft_model": model, "shaft_damping": cs,
                             "metrics": score(trace, twin)})
            speeds[model] = tr
            traces[(level, model)] = tr
        diff = speeds["dead_zone"]["omega_m"] - speeds["physical"]["omega_m"]
        excursion = speeds["physical"]["omega_m"] - speeds["physical"]["ref_velocity"]
        rms_diff = float(np.sqrt(np.mean(diff ** 2)))
        comparison.append({
            "damping": level, "shaft_damping": cs,
            "motor_speed_rms_difference": rms_diff,
            "motor_speed_peak_difference": float(np.max(np.abs(diff))),
            "relative_to_speed_excursion": rms_diff / float(np.sqrt(np.mean(excursion ** 2))),
            "time_in_gap": {m: score(speeds[m], None)["time_in_gap"] for m in MODELS},
        })
    low, high = comparison[0]["motor_speed_rms_difference"], comparison[1]["motor_speed_rms_difference"]
    return {
        "scenario": "tue-models",
        "description": __doc__.strip().splitlines()[0],
        "runs": runs,
        "model_comparison": comparison,
        "disagreement_ratio_high_to_low": high / low if low > 0 else float("inf"),
        "_traces": traces,
    }


def _plot(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(3, 2, figsize=(12, 9), sharex=True)
    for col, (level, cs) in enumerate(DAMPINGS.items()):
        for model, style in zip(MODELS, ("-", "--")):
            tr = result["_traces"][(level, model)]
            axes[0, col].plot(tr["t"], tr["omega_m"], style, label=f"{model}: motor")
            axes[0, col].plot(tr["t"], tr["omega_l"], style, label=f"{model}: load", alpha=0.6)
            axes[1, col].plot(tr["t"], tr["twist"], style, label=model)
            axes[2, col].plot(tr["t"], tr["shaft_torque"], style, label=model)
        alpha = result["_traces"][(level, MODELS[0])].alpha
        for sign in (-1, 1):
            axes[1, col].axhline(sign * alpha, color="grey", lw=0.5)
        axes[0, col].set_title(f"{level} shaft damping, cs = {cs:g} N·m·s/rad")
        axes[0, col].set_ylabel("speed (rad/s)")
        axes[1, col].set_ylabel("twist θd (rad)")
        axes[2, col].set_ylabel("shaft torque (N·m)")
        axes[2, col].set_xlabel("time (s)")
        for ax in axes[:, col]:
            ax.grid(True, alpha=0.3)
            ax.legend(fontsize=7)
    fig.suptitle("tue-models: dead-zone vs physical backlash model (TU/e report Fig. 3.1, 3.2)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


scenario("tue-models", "TU/e report §3.1: dead-zone vs physical shaft model at low and high damping", _plot)(_run)
