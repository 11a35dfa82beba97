"""tue-soft-switching: TU/e report §3.3, weak action. 10 rad/s, 400 N·m removed at 2 s.

G_high alone falls into a limit cycle once the load is gone, G_low does not; soft switching
blends them by the motor torque. `soft_switching` is the config's tuned blend (Tmin 100,
Tmax 300 N·m), `soft_switching_paper` the report's Tmin 0, Tmax = ks·α = 165 N·m.
"""

from __future__ import annotations

from gateway.bench.variants import preset

from gateway.bench.compare import compare, metric
from gateway.bench.plots import plot_runs
from gateway.bench.scenario import scenario

DURATION = 5.0
CONTROLLERS = ("g_high", "g_low", "soft_switching", "soft_switching_paper")
SETTLED = 0.05  # rad/s: osc_p2p below this is "settled"


def _run(progress) -> dict:
    cfg = preset("tue-dct-2006")
    runs, traces = compare(cfg, "motor", {n: cfg.controllers[n] for n in CONTROLLERS}, DURATION,
                           progress=progress, loaded=(1.0, 2.0))
    osc = {n: metric(runs, n, "osc_p2p") for n in CONTROLLERS}
    loaded = {n: metric(runs, n, "loaded_rms_error") for n in CONTROLLERS}
    return {
        "scenario": "tue-soft-switching",
        "description": __doc__.strip().splitlines()[0],
        "runs": runs,
        "claims": {
            "g_high_keeps_oscillating": osc["g_high"] >= SETTLED,
            "g_low_settles": osc["g_low"] < SETTLED,
            "soft_switching_settles": osc["soft_switching"] < SETTLED,
            "soft_switching_paper_settles": osc["soft_switching_paper"] < SETTLED,
            "soft_switching_loaded_error_over_g_high": loaded["soft_switching"] / loaded["g_high"],
        },
        "_traces": traces,
    }


def _plot(result: dict, path: str) -> None:
    plot_runs(result, path, title="tue-soft-switching: G_high, G_low and soft switching (TU/e report Fig. 3.9–3.14)")


scenario("tue-soft-switching", "TU/e report §3.3: G_high limit-cycles, G_low and soft switching settle", _plot)(_run)
