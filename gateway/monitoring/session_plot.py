"""The picture of a recorded session: per axis (columns), motor and load positions, motor −
load (the gap and the twist), and the commanded torque, with the gap crossings marked."""

from __future__ import annotations

from gateway.monitoring.session_trace import SessionTrace


def plot_session(trace: SessionTrace, path: str, title: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    axes = [a for a in trace.axes.values() if a.feedback_t or a.command_t]
    fig, grid = plt.subplots(3, max(1, len(axes)), figsize=(max(6.0, 4.5 * len(axes)), 8.0),
                             sharex=True, squeeze=False)
    for col, a in enumerate(axes):
        pos, gap, tq = grid[0][col], grid[1][col], grid[2][col]
        pos.plot(a.feedback_t, a.arrays("motor") * 1e3, lw=0.8, label="motor")
        if a.load_t:
            pos.plot(a.load_t, a.arrays("load") * 1e3, lw=0.8, label="load")
            t, d = a.gap()
            gap.plot(t, d * 1e3, lw=0.8, color="tab:purple")
        else:
            gap.text(0.5, 0.5, "no load encoder", ha="center", va="center", transform=gap.transAxes)
        tq.plot(a.command_t, a.torque, lw=0.8, color="tab:red")
        for t in a.crossings():
            for ax in (gap, tq):
                ax.axvline(t, color="0.7", lw=0.5, zorder=0)
        for t in a.emcy_t:
            tq.axvline(t, color="black", lw=1.2, ls="--")
        pos.set_title(f"{a.name} (node {a.node}): {len(a.crossings())} gap crossings")
        pos.legend(loc="upper right", fontsize=8)
        pos.set_ylabel("position, mrad")
        gap.set_ylabel("motor − load, mrad")
        tq.set_ylabel("commanded torque, N·m")
        tq.set_xlabel("time, s")
        for ax in (pos, gap, tq):
            ax.grid(True, lw=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
