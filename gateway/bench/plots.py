"""The figures people compare with the papers: speeds (or positions) of motor and load, the gap
angle, the switching weight v and the play estimates d̂± over time, one column per controller."""

from __future__ import annotations

import numpy as np


def first_speed_loop(traces: dict) -> bool:
    return next(iter(traces.values()))[0].speed_loop


def plot_runs(result: dict, path: str, *, title: str, window: tuple[float, float] | None = None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    traces = result["_traces"]
    labels = list(traces)
    rows = ["motion", "gap", "torque"] if first_speed_loop(traces) else ["motion", "speed", "gap", "torque"]
    if any(np.isfinite(tr["weight"]).any() for tr, _ in traces.values()):
        rows.append("weight")
    if any(np.isfinite(tr["play_plus"]).any() for tr, _ in traces.values()):
        rows.append("estimate")
    fig, axes = plt.subplots(len(rows), len(labels), figsize=(max(6.0, 4.2 * len(labels)), 2.6 * len(rows)),
                             sharex=True, squeeze=False)
    for col, label in enumerate(labels):
        tr, twin = traces[label]
        t = tr["t"]
        sel = slice(None) if window is None else (t >= window[0]) & (t <= window[1])
        for row, kind in enumerate(rows):
            ax = axes[row, col]
            if kind == "motion":
                if tr.speed_loop:
                    ax.plot(t[sel], tr["omega_m"][sel], label="motor")
                    ax.plot(t[sel], tr["omega_l"][sel], label="load", alpha=0.7)
                    ax.set_ylabel("speed (rad/s)")
                else:
                    ax.plot(t[sel], 1e3 * (tr["theta_l"] - tr["ref_position"])[sel], label="load error")
                    ax.plot(t[sel], 1e3 * (twin["theta_l"] - twin["ref_position"])[sel], label="twin", alpha=0.7)
                    ax.set_ylabel("load error (mrad)")
                ax.set_title(label)
            elif kind == "speed":  # position loops: the speeds, as Amara & Bordeneuve-Guibé Fig. 9 and 11
                ax.plot(t[sel], tr["omega_m"][sel], label="motor")
                ax.plot(t[sel], tr["omega_l"][sel], label="load", alpha=0.7)
                ax.set_ylabel("speed (rad/s)")
            elif kind == "gap":
                ax.plot(t[sel], tr["twist"][sel], label="twist θd")
                for s in (-1, 1):
                    ax.axhline(s * tr.alpha, color="grey", lw=0.5)
                ax.set_ylabel("gap angle (rad)")
            elif kind == "torque":
                ax.plot(t[sel], tr["motor_torque"][sel], label="motor")
                ax.plot(t[sel], tr["shaft_torque"][sel], label="shaft", alpha=0.7)
                ax.set_ylabel("torque (N·m)")
            elif kind == "weight":
                ax.plot(t[sel], tr["weight"][sel])
                ax.set_ylabel("switching weight v")
                ax.set_ylim(-0.05, 1.05)
            else:
                ax.plot(t[sel], 1e3 * tr["play_plus"][sel], label="d̂+")
                ax.plot(t[sel], 1e3 * tr["play_minus"][sel], label="d̂−")
                for s in (-1, 1):
                    ax.axhline(s * 1e3 * tr.alpha, color="grey", lw=0.5, ls="--")
                ax.set_ylabel("estimate (mrad)")
            ax.grid(True, alpha=0.3)
            if col == 0 and kind in ("motion", "speed", "torque", "estimate"):
                ax.legend(fontsize=7)
        axes[-1, col].set_xlabel("time (s)")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
