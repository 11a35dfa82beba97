"""`lashgate tune`'s work: search a compensator's parameters on the training cases, then report
the tuned against the present parameters (and PID) on held-out cases, with their own twins
(bench.library's rule), and write the config fragment.

Training: the canonical case library (motions of seed 0 and the mismatch grid). Held out: the
library drawn with another seed (other tones, tilts, turbulence, onsets and tiny motions) and
the same mismatch grid on those motions. Every evaluation is a lock-step run on the emulator;
the runs of a round go to every core. The search is seeded and its rounds have a fixed size, so
the same command gives the same result on any number of cores.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Callable

from gateway.bench.library import Case, against_pid, cases, goals, run_library, summary, versus_pid
from gateway.bench.metrics import score
from gateway.bench.motions import MotionSource
from gateway.bench.simulate import simulate, zero_play
from gateway.bench.variants import only_axis, with_controller
from gateway.config import MachineConfig
from gateway.config.tables import controller_table, layering_advice
from gateway.tuning.objective import cost
from gateway.tuning.search import Search
from gateway.tuning.space import TuneError, changes, space_of, values_of, with_values

START = 2.0
_TWINS: dict[str, object] = {}  # per worker process: PID's twin trace of each case, by case name


def _evaluate(args) -> dict:
    """One controller on one case, its shock against PID's twin of that case."""
    cfg, axis, case, controller, pid = args
    source = MotionSource(case.motion)
    machine = case.machine(cfg)
    twin = _TWINS.get(case.name)
    if twin is None:
        twin = _TWINS[case.name] = simulate(zero_play(with_controller(machine, pid)), case.motion.duration,
                                            motion=source)[axis]
    tr = simulate(with_controller(machine, controller), case.motion.duration, motion=source)[axis]
    return score(tr, twin, start=START)


def tuned_controller(cfg: MachineConfig, axis: str, name: str | None) -> tuple[str, object]:
    """(the TOML table it is written in, the controller config): [controllers.NAME] when named,
    else the axis' own."""
    if name is not None:
        if name not in cfg.controllers:
            raise TuneError(f"no [controllers.{name}] in {cfg.name} (it has: {', '.join(cfg.controllers) or 'none'})")
        return f"controllers.{name}", cfg.controllers[name]
    return controller_table(cfg, axis), cfg.axes[axis].controller


def fragment(table: str, fields: dict, space, note: list[str]) -> str:
    lines = [f"# {line}" for line in note] + [f"[{table}]"]
    units = {p.name: p.unit for p in space}
    for k, v in fields.items():
        text = f'"{v}"' if isinstance(v, str) else f"{v:.6g}"
        lines.append(f"{k} = {text}  # {units[k]}" if units.get(k) else f"{k} = {text}")
    return "\n".join(lines) + "\n"


def training_cases(play: float, seeds: tuple[int, ...]) -> list[Case]:
    """The libraries of the given seeds, one after the other (a seed named twice counts once)."""
    return [c for s in dict.fromkeys(seeds) for c in cases(play, seed=s)]


def tune(cfg: MachineConfig, axis: str, controller_name: str | None = None, *, budget: int = 24, seed: int = 0,
         workers: int | None = None, train_seeds: tuple[int, ...] = (0,), train: list[Case] | None = None,
         held: list[Case] | None = None,
         progress: Callable[[int, int, str], None] = lambda done, total, text: None, source: str = "") -> dict:
    if axis not in cfg.axes:
        raise TuneError(f"no axis {axis!r} in {cfg.name} (axes: {', '.join(cfg.axes)})")
    if "pid" not in cfg.controllers:
        raise TuneError(f"{cfg.name} has no [controllers.pid]: the tuning judges a compensator against PID")
    table_name, controller = tuned_controller(cfg, axis, controller_name)
    space = space_of(controller)
    pid = cfg.controllers["pid"]
    base = only_axis(cfg, axis)
    play = getattr(controller, "play", 0.0) or base.axes[axis].plant.shaft.backlash
    if seed + 1 in train_seeds:
        raise TuneError(f"the held-out cases are the library of seed {seed + 1}, which --train-seed also names: "
                        f"a tuning judged on its own training cases says nothing")
    train = training_cases(play, train_seeds) if train is None else train
    held = cases(play, seed=seed + 1) if held is None else held
    search = Search(space, values_of(controller, space), seed, budget)
    evaluations = len(train) * (budget + 1)
    report_runs = 2 * 3 * len(held)
    total = evaluations + report_runs
    done = 0
    workers = workers or os.cpu_count() or 1

    def tick(text: str) -> None:
        nonlocal done
        done += 1
        progress(done, total, text)

    with ProcessPoolExecutor(max_workers=workers) as pool:
        pid_runs = []
        for m in pool.map(_evaluate, [(base, axis, c, pid, pid) for c in train]):
            pid_runs.append(m)
            tick("PID on the training cases")
        while not search.done:
            points = search.propose()
            jobs = [(base, axis, c, with_values(controller, p), pid) for p in points for c in train]
            results = []
            for m in pool.map(_evaluate, jobs):
                results.append(m)
                tick(f"candidate {len(search.tried) + 1 + (len(results) - 1) // len(train)}/{budget}")
            costs = []
            for k, p in enumerate(points):
                costs.append(cost([versus_pid(results[k * len(train) + i], pid_runs[i]) for i in range(len(train))]))
            search.tell(points, costs)
    best, best_cost = search.best
    default_cost = search.tried[0][1]
    tuned = with_values(controller, best)

    def reported(d: int, n: int) -> None:
        progress(evaluations + d, total, "the report on held-out cases")

    results = run_library(base, axis, {"pid": pid, "default": controller, "tuned": tuned}, held, workers=workers,
                          progress=reported)
    table = against_pid(results)
    note = [f"lashgate tune: {table_name} on axis {axis} of {source or cfg.name}, seed {seed}, {budget} candidates",
            f"training cost {default_cost:.3f} (present parameters) -> {best_cost:.3f} over {len(train)} cases;",
            f"held-out: {len(held)} cases, see the report", *layering_advice(table_name)]
    text = fragment(table_name, changes(controller, best), space, note)
    return {
        "axis": axis, "controller": table_name, "type": controller.type, "seed": seed, "budget": budget,
        "train_seeds": list(dict.fromkeys(train_seeds)),
        "space": [{"name": p.name, "low": p.low, "high": p.high, "log": p.log, "unit": p.unit} for p in space],
        "default": values_of(controller, space), "tuned": best,
        "training": {"cases": [c.name for c in train], "cost_default": default_cost, "cost_tuned": best_cost,
                     "history": [{"values": p, "cost": c} for p, c in search.tried]},
        "held_out": {"cases": [c.name for c in held], "table": table, "summary": summary(table),
                     "goals": {label: goals(table, label) for label in ("default", "tuned")}},
        "fragment": text,
    }
