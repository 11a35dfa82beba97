"""tue-sine: position tracking of a sinusoid on the TU/e report's plant, with and without play.

A PID on motor position (the report's PATO experiment tracked positions) follows 0.5 rad at
0.5 Hz; the figure is the load error's RMS with the 0.1 rad play over the twin's (the report
measured about 1.8 on its set-up).
"""

from __future__ import annotations

import dataclasses

from gateway.bench.compare import compare, metric
from gateway.bench.plots import plot_runs
from gateway.bench.scenario import scenario
from gateway.bench.variants import map_axes, preset
from gateway.config import CueConfig, LoadConfig, SineComponent

DURATION = 8.0


def machine():
    """The report's plant without load steps, following the sine; the following-error watchdog is
    widened to 1 rad (the play alone is 0.1 rad, 5.7°)."""
    cue = CueConfig(kind="position", fade_in=1.0, sines=(SineComponent(amplitude=0.5, frequency=0.5),))
    return map_axes(preset("tue-dct-2006"), lambda a: dataclasses.replace(
        a, cue=cue, load=LoadConfig(), watchdog=dataclasses.replace(a.watchdog, max_position_error=1.0)))


def _run(progress) -> dict:
    cfg = machine()
    runs, traces = compare(cfg, "motor", {"pid_position": cfg.controllers["pid_position"]}, DURATION,
                           start=2.0, progress=progress)
    return {
        "scenario": "tue-sine",
        "description": __doc__.strip().splitlines()[0],
        "runs": runs,
        "error_ratio_with_play": metric(runs, "pid_position", "rms_error_ratio"),
        "paper_error_ratio": 1.8,
        "_traces": traces,
    }


def _plot(result: dict, path: str) -> None:
    plot_runs(result, path, title="tue-sine: position tracking with and without play (TU/e report §4)")


scenario("tue-sine", "TU/e report: sinusoid position tracking, load error with play over the twin's", _plot)(_run)
