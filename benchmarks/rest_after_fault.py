"""The cabin after a fault: the load's angle and speed, the motor torque and the brake's torque
when the gateway dies mid-motion, with the holding brake and without it.

    python benchmarks/rest_after_fault.py [--preset ensica-bench] [--output rest-after-fault.png]

The machine runs in lock-step (gateway and emulator cores) following its cue; at 2 s the
gateway stops sending. The drives' command watchdogs fault them, their brakes engage after the
configured delay; without a brake the load falls onto its end stop. Prints where each run came
to rest and writes the plot.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from gateway.config import load_preset  # noqa: E402
from harness import Machine  # noqa: E402


def trace(cfg, seconds: float, kill_at: float):
    m = Machine(cfg, gateway_silent_after=kill_at)
    m.gateway.enable(0.0)
    d = next(iter(m.emulator.drives.values()))
    rows = []
    t = 0.0
    while t < seconds:
        t += 0.002
        m.run(t)
        p = d.plant
        rows.append((t, p.theta_l, p.omega_l, d.motor_torque, p.brake_torque, p.stop_torque))
    return d, rows


def brake_state(d) -> str:
    if not d.cfg.plant.brake.holding_torque:
        return "none"
    return "holding" if d.plant.braked else "slipping" if d.brake_on else "released"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", default="ensica-bench", help="a one-axis preset with a brake and end stops")
    ap.add_argument("--seconds", type=float, default=8.0, help="simulated seconds")
    ap.add_argument("--output", "-o", type=Path, default=Path("rest-after-fault.png"), help="the plot")
    args = ap.parse_args()
    cfg = load_preset(args.preset)
    ax = next(iter(cfg.axes.values()))
    no_brake = dataclasses.replace(cfg, axes={n: dataclasses.replace(a, plant=dataclasses.replace(
        a.plant, brake=dataclasses.replace(a.plant.brake, holding_torque=0.0))) for n, a in cfg.axes.items()})
    runs = {f"brake {ax.plant.brake.holding_torque:g} N·m": trace(cfg, args.seconds, 2.0),
            "no brake": trace(no_brake, args.seconds, 2.0)}
    for label, (d, rows) in runs.items():
        t, theta, omega = rows[-1][:3]
        print(f"{label:18s} at {t:.1f} s: load at {theta:+.4f} rad, {omega:+.5f} rad/s; end-stop impacts "
              f"{d.plant.impacts} (fastest {d.plant.impact_speed:.3f} rad/s); drive {d.state.name.lower()}, "
              f"brake {brake_state(d)}")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(9, 9), sharex=True)
    for label, (d, rows) in runs.items():
        t = [r[0] for r in rows]
        for k, (axis, unit) in enumerate(zip(axes, ("load angle, rad", "load speed, rad/s", "motor torque, N·m",
                                                     "brake / end-stop torque, N·m"))):
            if k < 3:
                axis.plot(t, [r[k + 1] for r in rows], label=label)
            else:
                axis.plot(t, [r[4] for r in rows], label=f"{label}: brake")
                axis.plot(t, [r[5] for r in rows], "--", label=f"{label}: end stop")
            axis.set_ylabel(unit)
    stops = ax.plant.end_stops
    for limit in (stops.min, stops.max):
        if limit is not None:
            axes[0].axhline(limit, color="k", lw=0.6, ls=":")
    for axis in axes:
        axis.axvline(2.0, color="r", lw=0.6)
        axis.legend(loc="best", fontsize=7)
        axis.grid(alpha=0.3)
    axes[0].set_title(f"{cfg.name}: the gateway dies at 2 s (red); end stops dotted")
    axes[-1].set_xlabel("time, s")
    fig.tight_layout()
    fig.savefig(args.output, dpi=90)
    print(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
