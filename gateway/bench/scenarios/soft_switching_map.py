"""soft-switching-map: where soft switching settles. The TU/e report's rig at 10 rad/s; a load
step of 50 to 800 N·m, both signs, applied at 1 s or removed at 1 s (from a loaded steady state);
the controller started from other states (its integral offset by −400 to +400 N·m from the steady
value: the idle controller's integral with separate integrals, the one integral when shared).
Settled: the speed error's peak-to-peak over the last second under 0.05 rad/s.

Each blend (tuned thresholds 100/300 N·m, the report's 0/165 N·m) runs with one shared integral
and with the report's separate integrals.
"""

from __future__ import annotations

import dataclasses
import os
from concurrent.futures import ProcessPoolExecutor

from gateway.bench.metrics import score
from gateway.bench.scenario import scenario
from gateway.bench.simulate import simulate
from gateway.bench.variants import map_axes, preset, with_controller
from gateway.config import TorqueStep

DURATION = 4.0
STEP_AT = 1.0
SETTLED = 0.05  # rad/s
LOADS = (50.0, 100.0, 200.0, 400.0, 600.0, 800.0)
OFFSETS = (-400.0, -200.0, 0.0, 200.0, 400.0)
BLENDS = ("soft_switching", "soft_switching_paper")
MODES = ("shared", "separate")


def case_machine(cfg, load: float, applied: bool):
    step = TorqueStep(torque=load, start=STEP_AT) if applied else TorqueStep(torque=load, start=0.0, end=STEP_AT)
    return map_axes(cfg, lambda a: dataclasses.replace(a, load=dataclasses.replace(a.load, steps=(step,))))


def run_case(args) -> float:
    """The final second's speed-error peak-to-peak (rad/s) of one case."""
    blend, mode, load, applied, offset = args
    cfg = preset("tue-dct-2006")
    controller = dataclasses.replace(cfg.controllers[blend], integral=mode)
    machine = with_controller(case_machine(cfg, load, applied), controller)

    def prepare(gateway):
        c = gateway.axes["motor"].controller
        idle = c.low if c.weight >= 0.5 else c.high  # the controller the start's torque leaves idle
        target = c.integral if mode == "shared" else idle.integral
        target.reset(target.value + offset)

    tr = simulate(machine, DURATION, prepare=prepare)["motor"]
    return score(tr, None, start=0.0)["osc_p2p"]


def grid():
    return [(b, m, sign * load, applied, off) for b in BLENDS for m in MODES for load in LOADS for sign in (1, -1)
            for applied in (True, False) for off in OFFSETS]


def _run(progress) -> dict:
    cases = grid()
    with ProcessPoolExecutor(max_workers=os.cpu_count() or 1) as pool:
        osc = []
        for i, v in enumerate(pool.map(run_case, cases, chunksize=4)):
            osc.append(v)
            if (i + 1) % 20 == 0 or i + 1 == len(cases):
                progress(f"[{i + 1}/{len(cases)}] cases")
    rows = [{"blend": b, "integral": m, "load": load, "step": "applied" if applied else "removed", "offset": off,
             "osc_p2p": v, "settled": v < SETTLED} for (b, m, load, applied, off), v in zip(cases, osc)]
    settled = {f"{b}/{m}": sum(r["settled"] for r in rows if r["blend"] == b and r["integral"] == m)
               for b in BLENDS for m in MODES}
    per = len(cases) // (len(BLENDS) * len(MODES))
    return {
        "scenario": "soft-switching-map",
        "description": __doc__.strip().splitlines()[0],
        "runs": [],
        "map": rows,
        "settled_of": per,
        "settled": settled,
        "claims": {f"{k}_settles_everywhere": v == per for k, v in settled.items()},
    }


def _plot(result: dict, path: str) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    rows = result["map"]
    fig, axes = plt.subplots(len(BLENDS), len(MODES), figsize=(11, 7), squeeze=False)
    for i, b in enumerate(BLENDS):
        for j, m in enumerate(MODES):
            ax = axes[i, j]
            sel = [r for r in rows if r["blend"] == b and r["integral"] == m]
            cols = [(s, st) for s in (1, -1) for st in ("applied", "removed")]
            grid_ = np.zeros((len(OFFSETS), len(LOADS) * len(cols)))
            for r in sel:
                col = cols.index((1 if r["load"] > 0 else -1, r["step"])) * len(LOADS) + LOADS.index(abs(r["load"]))
                grid_[OFFSETS.index(r["offset"]), col] = r["osc_p2p"]
            ax.imshow(np.log10(grid_ + 1e-3), aspect="auto", cmap="RdYlGn_r", vmin=-3, vmax=1.5)
            for (y, x), v in np.ndenumerate(grid_):
                ax.text(x, y, "✓" if v < SETTLED else "×", ha="center", va="center", fontsize=7)
            ax.set_xticks(range(grid_.shape[1]),
                          [f"{'+' if s > 0 else '−'}{int(l)}{'a' if st == 'applied' else 'r'}"
                           for s, st in cols for l in LOADS], rotation=90, fontsize=6)
            ax.set_yticks(range(len(OFFSETS)), [f"{o:+.0f}" for o in OFFSETS], fontsize=7)
            ax.set_ylabel("integral offset (N·m)")
            ax.set_title(f"{b}, {m} integral: {result['settled'][f'{b}/{m}']}/{result['settled_of']} settle",
                         fontsize=9)
    fig.suptitle("soft switching: settled (✓) or limit cycle (×) after a load step (N·m; a applied, r removed)")
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


scenario("soft-switching-map", "Soft switching after load steps of 50-800 N·m from any controller state: "
         "shared vs separate integrals", _plot)(_run)
