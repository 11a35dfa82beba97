"""spring-balance: the motion library on the machine with its springs set to carry less of the
cabin's weight, from all of it down to Amara & Bordeneuve-Guibé's 30 % under-balance. The motors
then hold the rest, a standing torque on one flank: a motion whose shaft-torque swings stay
smaller never crosses the play and gives no shock, whatever the controller; a stronger one still
crosses. Per setting and controller (PID and the machine's own, each model told the setting):
how many motions stay under the 0.035 m/s² perception threshold at the seat, the median and worst
seat shock, and the rms torque against the fully balanced machine's (the heat goes with its
square). The trade a machine builder sets with the springs' preload.
"""

from __future__ import annotations

import statistics

from gateway.bench.library import cases, run_library
from gateway.bench.metrics import PERCEPTION
from gateway.bench.scenario import ScenarioRefused, scenario
from gateway.bench.scenarios.ensica import AXIS, balanced_axis
from gateway.bench.variants import BENCH_MACHINE, BENCH_SEED, only_axis, with_balance
from gateway.mechanics.gravity import STANDARD_GRAVITY, GravityTorque

BALANCES = (1.0, 0.975, 0.95, 0.925, 0.9, 0.85, 0.8, 0.7)  # the share of the weight the springs carry


def compared(cfg, axis: str) -> dict:
    """PID (the yardstick) and the axis' own controller, by their [controllers] names."""
    if "pid" not in cfg.controllers:
        raise ScenarioRefused(f"{cfg.name} has no [controllers.pid]: the sweep compares the axis' controller "
                              "with PID")
    own = cfg.axes[axis].controller
    name = next((n for n, c in cfg.controllers.items() if c == own), own.type)
    return {"pid": cfg.controllers["pid"], name: own}


def standing_torque(cfg, axis: str) -> float:
    """N·m the motors hold at mid-stroke: the weight less what the springs carry there."""
    return GravityTorque(cfg.axes[axis].load.gravity)(0.0)


def figures(results: dict, balanced: dict, label: str) -> dict:
    """One setting's figures for one controller: `results` and `balanced` are run_library's
    {motion: {label: metrics}} at this setting and with the springs carrying the whole weight."""
    shock = {m: row[label]["seat_shock_peak"] for m, row in results.items()}
    torque = [row[label]["torque_rms"] for row in results.values()]
    worst = max(shock, key=shock.get)
    return {
        "motions": len(shock),
        "imperceptible": sum(1 for v in shock.values() if v < PERCEPTION),
        "seat_shock_median": statistics.median(shock.values()),
        "seat_shock_worst": shock[worst],
        "worst_motion": worst,
        "torque_rms_median": statistics.median(torque),
        "torque_rms_over_balanced": statistics.median(
            row[label]["torque_rms"] / balanced[m][label]["torque_rms"] for m, row in results.items()),
        "torque_peak": max(row[label]["torque_peak"] for row in results.values()),
        "rms_error_median": statistics.median(row[label]["rms_error"] for row in results.values()),
    }


def _run(progress) -> dict:
    given = BENCH_MACHINE.get()
    axis = AXIS if given is None else next(iter(given.axes))
    cfg = balanced_axis() if given is None else only_axis(given, axis)
    a = cfg.axes[axis]
    if a.load.gravity.weight_torque <= 0.0:
        raise ScenarioRefused(f"{cfg.name}: axis {axis} has no weight ([axis.{axis}.load.gravity] weight_torque "
                              "is 0): there is nothing for the springs to leave on the motors")
    seed = BENCH_SEED.get()
    motions = cases(a.plant.shaft.backlash, seed, mismatches=False)
    labels = compared(cfg, axis)
    per_setting = len(motions) * len(labels)
    points, runs, balanced = [], [], None
    for i, b in enumerate(BALANCES, start=1):
        machine = with_balance(cfg, b)
        results = run_library(machine, axis, compared(machine, axis), motions)
        progress(f"[{i * per_setting}/{len(BALANCES) * per_setting}] runs")
        balanced = balanced or results  # BALANCES starts with the whole weight on the springs
        torque = standing_torque(machine, axis)
        points.append({"balance": b, "standing_torque": torque,
                       "standing_mass": torque / (STANDARD_GRAVITY * a.load.seat_radius),
                       "controllers": {label: figures(results, balanced, label) for label in labels}})
        runs += [{"controller": label, "plant": "backlash", "case": m, "balance": b, "metrics": metrics}
                 for m, row in results.items() for label, metrics in row.items()]
    return {
        "scenario": "spring-balance",
        "description": __doc__.strip().splitlines()[0],
        "machine": cfg.name, "axis": axis, "seed": seed,
        "weight_torque": a.load.gravity.weight_torque, "seat_radius": a.load.seat_radius,
        "points": points,
        "runs": runs,
        "perception_threshold": PERCEPTION,
    }


def quietest(result: dict, label: str) -> dict | None:
    """The least standing torque at which at least half the motions are imperceptible."""
    return next((p for p in result["points"]
                 if 2 * p["controllers"][label]["imperceptible"] >= p["controllers"][label]["motions"]), None)


def _text(result: dict) -> str:
    from gateway.cli.common import table as render

    labels = list(result["points"][0]["controllers"])
    head = ["springs carry", "standing torque"]
    for label in labels:
        head += [f"{label}: quiet", "seat shock median / worst", "torque rms (x balanced)"]
    rows = []
    for p in result["points"]:
        cells = [f"{100 * p['balance']:.1f} %", f"{p['standing_torque']:.1f} N·m ({p['standing_mass']:.1f} kg)"]
        for label in labels:
            f = p["controllers"][label]
            cells += [f"{f['imperceptible']}/{f['motions']}",
                      f"{f['seat_shock_median']:.3f} / {f['seat_shock_worst']:.3f} m/s²",
                      f"{f['torque_rms_median']:.1f} N·m (x{f['torque_rms_over_balanced']:.2f})"]
        rows.append(cells)
    seed = result.get("seed", 0)
    n = result["points"][0]["controllers"][labels[0]]["motions"]
    lines = [f"{result['machine']}, axis {result['axis']}: weight {result['weight_torque']:.0f} N·m on the crank, "
             f"{n} motions " + ("of the canonical library (seed 0)" if seed == 0 else f"drawn with seed {seed}"),
             "(quiet: motions whose seat shock stays under the 0.035 m/s² perception threshold; kg: the "
             "weight at the seat the standing torque is; torque rms: the median motion's, x its ratio to the "
             "fully balanced machine's)",
             render(head, rows), ""]
    for label in labels:
        p = quietest(result, label)
        if p is None:
            lines.append(f"{label}: no setting here makes half the motions imperceptible")
            continue
        f = p["controllers"][label]
        lines.append(f"{label}: half the motions or more imperceptible from a standing torque of "
                     f"{p['standing_torque']:.1f} N·m (springs at {100 * p['balance']:.1f} %), at x"
                     f"{f['torque_rms_over_balanced']:.2f} the rms torque (x{f['torque_rms_over_balanced'] ** 2:.2f} "
                     f"the heat); the strongest motions still cross: worst {f['seat_shock_worst']:.3f} m/s² "
                     f"({f['worst_motion']})")
    return "\n".join(lines)


def _plot(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    points = result["points"]
    x = [p["standing_torque"] for p in points]
    labels = list(points[0]["controllers"])
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.2))
    for label in labels:
        f = [p["controllers"][label] for p in points]
        line, = axes[0].plot(x, [v["seat_shock_median"] for v in f], "o-", label=f"{label}: median")
        axes[0].plot(x, [v["seat_shock_worst"] for v in f], "s--", color=line.get_color(), label=f"{label}: worst")
        axes[1].plot(x, [v["imperceptible"] for v in f], "o-", color=line.get_color(), label=label)
        axes[2].plot(x, [v["torque_rms_over_balanced"] for v in f], "o-", color=line.get_color(), label=label)
    axes[0].axhline(PERCEPTION, color="red", lw=1, ls="--", label="perception threshold 0.035 m/s²")
    axes[0].set_yscale("log")
    axes[0].set_title("seat shock over the motions (m/s²)", fontsize=9)
    axes[1].set_title(f"motions under the perception threshold (of {points[0]['controllers'][labels[0]]['motions']})",
                      fontsize=9)
    axes[2].set_title("rms torque / the fully balanced machine's (median motion)", fontsize=9)
    for ax in axes:
        ax.set_xlabel("standing torque the springs leave on the motor (N·m)")
        ax.grid(True, alpha=0.3, which="both")
        ax.legend(fontsize=7)
    fig.suptitle(f"{result['machine']}: the springs' share of the weight, against shock and torque")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


scenario("spring-balance", "the motion library with the springs carrying 100 % down to 70 % of the weight: "
         "shock against standing torque", _plot, _text, takes_machine=True, draws_motions=True)(_run)
