"""tue-torque-observer: TU/e report §3.2, strong action. 10 rad/s, 400 N·m on at 5 s, off at 7 s.

The report's faster torque loop (td 0.6 ms, te 0.8 ms); PI (P 40, I 400) against the same PI
plus K0 = 0.1 of the filtered shaft-torque estimate, which shortens the time in the gap.
"""

from __future__ import annotations

import dataclasses

from gateway.bench.compare import compare, metric
from gateway.bench.plots import plot_runs
from gateway.bench.scenario import scenario
from gateway.bench.variants import map_axes, with_drive, preset
from gateway.config import TorqueStep

DURATION = 9.0
CONTROLLERS = ("pi", "pi_observer")


def machine():
    cfg = with_drive(preset("tue-dct-2006"), delay=0.0006, lag=0.0008)
    step = TorqueStep(torque=400.0, start=5.0, end=7.0)
    return map_axes(cfg, lambda a: dataclasses.replace(a, load=dataclasses.replace(a.load, steps=(step,))))


def _run(progress) -> dict:
    cfg = machine()
    runs, traces = compare(cfg, "motor", {n: cfg.controllers[n] for n in CONTROLLERS}, DURATION,
                           start=4.0, progress=progress)
    gap = {n: metric(runs, n, "time_in_gap") for n in CONTROLLERS}
    return {
        "scenario": "tue-torque-observer",
        "description": __doc__.strip().splitlines()[0],
        "runs": runs,
        "claims": {"pi_observer_less_time_in_gap": gap["pi_observer"] < gap["pi"],
                   "time_in_gap_ratio": gap["pi_observer"] / gap["pi"] if gap["pi"] else None},
        "_traces": traces,
    }


def _plot(result: dict, path: str) -> None:
    plot_runs(result, path, title="tue-torque-observer: PI vs PI with load-torque observer (TU/e report Fig. 3.3–3.6)",
              window=(4.0, DURATION))


scenario("tue-torque-observer", "TU/e report §3.2: PI with load-torque observer spends less time in the gap", _plot)(_run)
