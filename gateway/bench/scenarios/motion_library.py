"""library: every position compensator against PID over the bench's case library on the default
machine's front axis: the motion library (multisines, slow tilts, turbulence, onsets and
washout, tiny motions near a reversal) on the nominal plant, and the plant-mismatch grid
(inertias and stiffness ±30 %, play ×0.5 to ×2, friction ×0.3 and ×3, damping ×0.3 and ×3, the
compensators' models left nominal) on a multisine and a turbulence. Each case reports tracking
(rms over the twin's, and over PID's), seat shock (m/s², the load's acceleration beyond the
twin's at the seat) over PID's and torque over PID's; then the median and the worst case. PID
with its gains 0.1 % higher runs beside them: how far its figures move from PID's is the noise
floor of the comparison (whether an impact in the gap happens at all turns on such trifles). The
column ω is the characteristic frequency of the shaft torque the torque inverse predicts (rad/s):
above its max_torque_frequency it is the plain loop, unless its recent reversals were all strong
(strong_reversal).
"""

from __future__ import annotations

from gateway.bench.library import (NOISE_LABEL, against_pid, cases, goals, noise_yardstick, run_library, summary,
                                   torque_frequency)
from gateway.bench.metrics import PERCEPTION
from gateway.bench.scenario import ScenarioRefused, scenario
from gateway.bench.scenarios.ensica import AXIS, balanced_axis, with_sensor
from gateway.bench.variants import BENCH_MACHINE, BENCH_SEED, only_axis

CONTROLLERS = ("pid", "linuxcnc", "fuzzy_inverse", "torque_inverse_cue", "torque_inverse")


def controllers(cfg) -> dict:
    """The machine's position compensators of CONTROLLERS (those it has), the adaptive ones
    learning from the load encoder where there is one; PID is required (the yardstick)."""
    lib = cfg.controllers
    if "pid" not in lib:
        raise ScenarioRefused(f"{cfg.name} has no [controllers.pid]: the library compares every compensator "
                              "with PID")
    out = {}
    for name in CONTROLLERS:
        if name in lib:
            c = lib[name]
            out[name] = with_sensor(c, "load") if getattr(c, "adaptation", None) is not None and \
                next(iter(cfg.axes.values())).encoder.has_load_encoder else c
    return out


def _run(progress) -> dict:
    given = BENCH_MACHINE.get()
    axis = AXIS if given is None else next(iter(given.axes))
    cfg = balanced_axis() if given is None else only_axis(given, axis)
    seed = BENCH_SEED.get()
    case_list = cases(cfg.axes[axis].plant.shaft.backlash, seed)
    compared = controllers(cfg)
    compared[NOISE_LABEL] = noise_yardstick(compared["pid"])
    step = max(1, len(case_list) * len(compared) // 20)

    def told(done: int, total: int) -> None:
        if done % step == 0 or done == total:
            progress(f"[{done}/{total}] runs")

    results = run_library(cfg, axis, compared, case_list, progress=told)
    table = against_pid(results)
    return {
        "scenario": "library",
        "description": __doc__.strip().splitlines()[0],
        "machine": cfg.name, "axis": axis, "seed": seed,
        "runs": [{"controller": label, "plant": "backlash", "case": case, "metrics": m}
                 for case, row in results.items() for label, m in row.items()],
        "cases": {c.name: c.motion.summary + (f"; {c.plant.name}" if c.plant else "") for c in case_list},
        "torque_frequency": ({c.name: torque_frequency(c.motion, compared["torque_inverse"], 1.0 / cfg.cycle_hz)
                              for c in case_list} if "torque_inverse" in compared else {}),
        "against_pid": table,
        "summary": summary(table),
        "goals": {label: goals(table, label) for label in next(iter(table.values()))
                  if label not in ("pid", NOISE_LABEL)},
        "perception_threshold": PERCEPTION,
    }


def _plot(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    table = result["against_pid"]
    labels = list(next(iter(table.values())))
    panels = (("seat_shock", "seat shock beyond the twin's (m/s²)", PERCEPTION),
              ("rms_error_ratio", "load rms error / twin's", 1.0),
              ("shock_over_pid", "seat shock / PID's", 1.0),
              ("torque_over_pid", "rms torque / PID's", 1.02))
    fig, axes = plt.subplots(1, len(panels), figsize=(4.2 * len(panels), 4.6))
    for ax, (fig_key, title, line) in zip(axes, panels):
        data = [[row[label][fig_key] for row in table.values()] for label in labels]
        ax.boxplot(data, whis=(0, 100), widths=0.5, showfliers=False)
        rng = np.random.default_rng(0)
        for k, values in enumerate(data, start=1):
            ax.scatter(k + rng.uniform(-0.15, 0.15, len(values)), values, s=8, alpha=0.6)
        ax.axhline(line, color="red", lw=1, ls="--",
                   label="perception threshold 0.035 m/s²" if fig_key == "seat_shock" else None)
        ax.set_xticks(range(1, len(labels) + 1), labels, rotation=30, fontsize=8)
        ax.set_yscale("log")
        ax.set_title(title, fontsize=9)
        ax.grid(True, alpha=0.3, which="both")
        if fig_key == "seat_shock":
            ax.legend(fontsize=7)
    fig.suptitle(f"the case library ({len(table)} cases): every case a dot, the box its median and quartiles")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _text(result: dict) -> str:
    from gateway.cli.common import table as render

    table = result["against_pid"]
    labels = list(next(iter(table.values())))
    freq = result.get("torque_frequency", {})
    head = ["case", "ω of T̂s"] + [f"{label}: rms/twin shock/PID torque/PID" for label in labels]
    rows = [[case, f"{freq[case]:5.1f}" if freq.get(case) is not None else ""]
            + [f"{r['rms_error_ratio']:6.2f} {r['shock_over_pid']:5.2f} {r['torque_over_pid']:5.3f}"
               for r in row.values()] for case, row in table.items()]
    for stat in ("median", "worst"):
        rows.append([stat, ""] + [" ".join(f"{result['summary'][label][f][stat]:{w}}" for f, w in
                                       (("rms_error_ratio", "6.2f"), ("shock_over_pid", "5.2f"),
                                        ("torque_over_pid", "5.3f"))) for label in labels])
    seed = result.get("seed", 0)
    lines = [f"{len(table)} cases, " + ("the canonical library (seed 0)" if seed == 0 else
                                        f"motions drawn with seed {seed} (no tuning saw them)"),
             render(head, rows), ""]
    for label in labels:
        if label == "pid":
            continue
        figures = result["summary"][label]
        lines.append(f"{label} over PID, median / worst (case): " + "; ".join(
            f"{name} {figures[f]['median']:.3f} / {figures[f]['worst']:.3f} ({figures[f]['worst_case']})"
            for name, f in (("tracking", "rms_over_pid"), ("seat shock", "shock_over_pid"),
                            ("torque", "torque_over_pid"))))
    lines.append("")
    for label, g in result["goals"].items():
        lines.append(f"{label}: " + ", ".join(f"{k} {'yes' if v else 'NO'}" for k, v in g.items()))
    noise = result["summary"].get(NOISE_LABEL)
    if noise:
        lines.append(f"noise floor ({NOISE_LABEL}, PID with every gain 0.1 % higher, over PID): worst tracking "
                     f"{noise['rms_over_pid']['worst']:.3f}, shock {noise['shock_over_pid']['worst']:.3f} "
                     f"({noise['shock_over_pid']['worst_case']}), torque {noise['torque_over_pid']['worst']:.3f}: "
                     "a figure within it of 1 is not told apart from PID's")
    return "\n".join(lines)


scenario("library", "every position compensator against PID over the motion library and plant-mismatch grid",
         _plot, _text, takes_machine=True, draws_motions=True)(_run)

