"""The bench's case library: the motion library on the nominal plant, and a plant-mismatch grid
(the plant changed, every controller's model left at the nominal values) on two motions.

A case runs each controller on the axis with play and on its zero-play twin (bench.compare's
rule), scored after the fade-in; the figures that judge a compensator are taken against PID on
the same case: tracking (rms error over the twin's), seat shock and torque. `run_library` runs
every (case, controller) pair on every core, in a fixed order, so a run is repeatable; its
summary gives per controller the median and the worst case of each figure.
"""

from __future__ import annotations

import dataclasses
import os
import statistics
from concurrent.futures import ProcessPoolExecutor
from contextlib import nullcontext
from dataclasses import dataclass
from typing import Callable

from gateway.bench.metrics import PERCEPTION, score
from gateway.bench.motions import FADE, Motion, MotionSource, library as motion_library
from gateway.bench.scenario import ScenarioRefused
from gateway.bench.simulate import simulate, zero_play
from gateway.bench.variants import map_axes, with_controller
from gateway.config import AxisConfig, ControllerConfig, MachineConfig
from gateway.mechanics.gravity import STANDARD_GRAVITY

START = FADE  # s: scored after the fade-in


@dataclass(frozen=True)
class PlantChange:
    """A plant unlike the controllers' model: factors on the plant's own values, and a cabin heavier
    (or lighter) on the same springs."""

    name: str
    factors: tuple[tuple[str, float], ...] = ()  # (plant field or shaft.FIELD, factor)
    added_mass: float = 0.0  # kg per crank (a heavier pilot), the springs' force as it was set

    def apply(self, a: AxisConfig) -> AxisConfig:
        plant, shaft = a.plant, a.plant.shaft
        for key, factor in self.factors:
            if key.startswith("shaft."):
                f = key.removeprefix("shaft.")
                shaft = dataclasses.replace(shaft, **{f: getattr(shaft, f) * factor})
            else:
                plant = dataclasses.replace(plant, **{key: getattr(plant, key) * factor})
        a = dataclasses.replace(a, plant=dataclasses.replace(plant, shaft=shaft))
        return _heavier(a, self.added_mass) if self.added_mass else a


def _heavier(a: AxisConfig, mass: float) -> AxisConfig:
    """The cabin `mass` kg heavier on its crank (the crank radius is the seat's lever): its weight
    torque up by m·g·r, the share the springs carry down so that their force stays as it was set.
    A cabin cannot be lighter than none: the weight stops at zero."""
    g = a.load.gravity
    weight = max(0.0, g.weight_torque + mass * STANDARD_GRAVITY * a.load.seat_radius)
    balance = g.balance * g.weight_torque / weight if weight > 0.0 else g.balance
    gravity = dataclasses.replace(g, weight_torque=weight, balance=balance)
    return dataclasses.replace(a, load=dataclasses.replace(a.load, gravity=gravity))


def _friction(k: float) -> tuple[tuple[str, float], ...]:
    return tuple((f, k) for f in ("motor_viscous", "load_viscous", "motor_coulomb", "load_coulomb"))


MISMATCHES = (
    PlantChange("load inertia -30%", (("load_inertia", 0.7),)),
    PlantChange("load inertia +30%", (("load_inertia", 1.3),)),
    PlantChange("motor inertia -30%", (("motor_inertia", 0.7),)),
    PlantChange("motor inertia +30%", (("motor_inertia", 1.3),)),
    PlantChange("stiffness -30%", (("shaft.stiffness", 0.7),)),
    PlantChange("stiffness +30%", (("shaft.stiffness", 1.3),)),
    PlantChange("play x0.5", (("shaft.backlash", 0.5),)),
    PlantChange("play x1.5", (("shaft.backlash", 1.5),)),
    PlantChange("play x2", (("shaft.backlash", 2.0),)),
    PlantChange("friction x0.3", _friction(0.3)),
    PlantChange("friction x3", _friction(3.0)),
    PlantChange("damping x0.3", (("shaft.damping", 0.3),)),
    PlantChange("damping x3", (("shaft.damping", 3.0),)),
    PlantChange("cabin +10 kg", added_mass=10.0),
    PlantChange("cabin -10 kg", added_mass=-10.0),
)
MISMATCH_MOTIONS = ("multisine", "turbulence")  # the mismatch grid runs on the first motion of these families


@dataclass(frozen=True)
class Case:
    motion: Motion
    plant: PlantChange | None = None

    @property
    def name(self) -> str:
        return self.motion.name + (f" / {self.plant.name}" if self.plant else "")

    def machine(self, cfg: MachineConfig) -> MachineConfig:
        return cfg if self.plant is None else map_axes(cfg, self.plant.apply)


def cases(play: float, seed: int = 0, mismatches: bool = True) -> list[Case]:
    """Every motion of the library on the nominal plant; then each mismatch on the bench cue and
    the first turbulence. Another seed draws other turbulence (cases a tuning did not see)."""
    motions = motion_library(play, seed)
    out = [Case(m) for m in motions]
    if mismatches:
        chosen = [next(m for m in motions if m.family == family) for family in MISMATCH_MOTIONS]
        out += [Case(m, p) for p in MISMATCHES for m in chosen]
    return out


def run_one(cfg: MachineConfig, axis: str, case: Case, controller: ControllerConfig, start: float = START) -> dict:
    """One controller on one case: its backlash-plant figures (scored against its own twin)."""
    machine = with_controller(case.machine(cfg), controller)
    source = MotionSource(case.motion)
    twin = simulate(zero_play(machine), case.motion.duration, motion=source)[axis]
    tr = simulate(machine, case.motion.duration, motion=source)[axis]
    return score(tr, twin, start=start)


def _job(args) -> dict:
    return run_one(*args)


def run_library(cfg: MachineConfig, axis: str, controllers: dict[str, ControllerConfig], case_list: list[Case], *,
                workers: int | None = None, progress: Callable[[int, int], None] = lambda done, total: None
                ) -> dict[str, dict[str, dict]]:
    """{case name: {controller label: metrics}} for every pair, on `workers` processes (default:
    every core). The order of the results does not depend on the workers."""
    jobs = [(cfg, axis, case, controller) for case in case_list for controller in controllers.values()]
    keys = [(case.name, label) for case in case_list for label in controllers]
    workers = workers or os.cpu_count() or 1
    results: dict[str, dict[str, dict]] = {case.name: {} for case in case_list}
    with ProcessPoolExecutor(max_workers=workers) if workers > 1 else nullcontext() as pool:
        for i, ((case, label), m) in enumerate(zip(keys, (pool.map if pool else map)(_job, jobs))):
            results[case][label] = m
            progress(i + 1, len(jobs))
    return results


def torque_frequency(motion: Motion, controller: ControllerConfig, dt: float, start: float = START) -> float | None:
    """The characteristic frequency (rad/s) of the shaft torque a torque inverse predicts for the
    motion, as it estimates it (TorqueFrequency over its fade_time, at the loop's period), averaged
    over the scored part; None for a controller that predicts no torque."""
    from gateway.control.torque_reversals import TorqueFrequency
    from gateway.control.torque_observer import load_torque
    from gateway.mechanics.gravity import GravityTorque

    if getattr(controller, "type", None) != "torque_inverse":
        return None
    gravity = GravityTorque(controller.gravity)
    freq = TorqueFrequency.of(controller)
    seen = []
    for i in range(int(motion.duration / dt)):
        r = motion(i * dt)
        w = freq.step(load_torque(controller.model, gravity, r.position, r.velocity, r.acceleration), dt)
        if i * dt >= start:
            seen.append(w)
    return statistics.fmean(seen) if seen else None


NOISE_LABEL = "pid_gains_+0.1%"


def noise_yardstick(pid: ControllerConfig) -> ControllerConfig:
    """PID with every gain 0.1 % higher: no better and no worse than PID, so its figures over PID's
    show how far a figure moves for nothing (an impact in the gap that happens or not), the
    noise floor against which 'worse than PID' is read."""
    return dataclasses.replace(pid, kp=pid.kp * 1.001, ki=pid.ki * 1.001, kd=pid.kd * 1.001)


def versus_pid(m: dict, pid: dict) -> dict:
    """A controller's figures over PID's on the same case: tracking, seat shock (the denominator at
    least the perception threshold: two shocks nobody feels are not told apart by their ratio)
    and torque."""
    if not pid["torque_rms"] > 0.0 or not pid["rms_error"] > 0.0:
        raise ScenarioRefused("PID commanded no torque (or tracked without error) on a case: its axis did not run "
                              "(a fault at the start?), so nothing can be compared with it")
    return {"rms_over_pid": m["rms_error"] / pid["rms_error"],
            "shock_over_pid": m["seat_shock_peak"] / max(pid["seat_shock_peak"], PERCEPTION),
            "torque_over_pid": m["torque_rms"] / pid["torque_rms"]}


def against_pid(results: dict[str, dict[str, dict]], reference: str = "pid") -> dict[str, dict[str, dict]]:
    """Per case and controller: rms error over the twin's, and versus_pid's figures."""
    table: dict[str, dict[str, dict]] = {}
    for case, by_controller in results.items():
        pid = by_controller[reference]
        table[case] = {}
        for label, m in by_controller.items():
            table[case][label] = {"rms_error_ratio": m["rms_error_ratio"], **versus_pid(m, pid),
                                  "seat_shock": m["seat_shock_peak"], "seat_jerk": m["seat_jerk_peak"]}
    return table


FIGURES = ("rms_error_ratio", "rms_over_pid", "shock_over_pid", "torque_over_pid", "seat_shock")


def summary(table: dict[str, dict[str, dict]]) -> dict[str, dict[str, dict]]:
    """Per controller and figure: the median, the worst value and the case it came from."""
    labels = next(iter(table.values())).keys()
    out: dict[str, dict[str, dict]] = {}
    for label in labels:
        out[label] = {}
        for fig in FIGURES:
            values = {case: row[label][fig] for case, row in table.items()}
            worst = max(values, key=values.get)
            out[label][fig] = {"median": statistics.median(values.values()), "worst": values[worst],
                               "worst_case": worst}
    return out


def goals(table: dict[str, dict[str, dict]], label: str) -> dict[str, bool]:
    """The compensator's goals over the library: never worse than PID on tracking, shock or torque
    (+2 %) in any case; median rms ratio ≤ 1.2 of the twin; median shock ≤ 0.2 of PID's, worst ≤ 0.5."""
    rows = [row[label] for row in table.values()]
    return {
        "never_worse_than_pid_tracking": all(r["rms_over_pid"] <= 1.0 for r in rows),
        "never_worse_than_pid_shock": all(r["shock_over_pid"] <= 1.0 for r in rows),
        "never_worse_than_pid_torque_2pct": all(r["torque_over_pid"] <= 1.02 for r in rows),
        "median_rms_ratio_le_1.2": statistics.median(r["rms_error_ratio"] for r in rows) <= 1.2,
        "median_shock_le_0.2_of_pid": statistics.median(r["shock_over_pid"] for r in rows) <= 0.2,
        "worst_shock_le_0.5_of_pid": max(r["shock_over_pid"] for r in rows) <= 0.5,
    }
