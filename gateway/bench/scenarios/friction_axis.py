"""friction-axis: a play-dominated axis (heavy load friction, light load inertia, no weight),
where the gear rests on the flank of the velocity's sign, so Amara & Bordeneuve-Guibé's velocity-scheduled
inverse is the right model. The default machine's drive with a 1.5 kg·m² load, 80 N·m Coulomb
and 50 N·m·s/rad viscous friction on the load; every compensator's model is told so.
"""

from __future__ import annotations

import dataclasses

from gateway.bench.compare import compare, metric
from gateway.bench.plots import plot_runs
from gateway.bench.scenario import scenario
from gateway.bench.scenarios.ensica import AXIS, START, balanced_axis, with_sensor
from gateway.bench.variants import map_axes

DURATION = 10.0
LOAD = {"load_inertia": 1.5, "load_coulomb": 80.0, "load_viscous": 50.0}


def machine():
    def change(a):
        plant = dataclasses.replace(a.plant, **LOAD)
        load = dataclasses.replace(a.load, gravity=dataclasses.replace(a.load.gravity, weight_torque=0.0))
        return dataclasses.replace(a, plant=plant, load=load)
    return map_axes(balanced_axis(), change)


def told(controller, plant):
    """The compensator with its model of the load, and its loop's feed-forwards, changed to this
    axis' plant."""
    if hasattr(controller, "model"):
        controller = dataclasses.replace(controller, model=dataclasses.replace(controller.model, **LOAD))
    if hasattr(controller, "gravity"):
        controller = dataclasses.replace(controller, gravity=dataclasses.replace(controller.gravity, weight_torque=0.0))
    if controller.type in ("pid", "fuzzy_inverse", "linuxcnc"):
        loop = controller if controller.type == "pid" else controller.loop
        loop = dataclasses.replace(loop, acceleration_ff=plant.motor_inertia + plant.load_inertia,
                                   velocity_ff=plant.motor_viscous + plant.load_viscous)
        controller = loop if controller.type == "pid" else dataclasses.replace(controller, loop=loop)
    return controller


def _run(progress) -> dict:
    cfg = machine()
    lib, plant = cfg.controllers, cfg.axes[AXIS].plant
    controllers = {"pid": told(lib["pid"], plant), "linuxcnc": told(lib["linuxcnc"], plant),
                   "fuzzy_inverse": told(with_sensor(lib["fuzzy_inverse"], "load"), plant),
                   "torque_inverse": told(with_sensor(lib["torque_inverse"], "load"), plant)}
    runs, traces = compare(cfg, AXIS, controllers, DURATION, start=START, progress=progress)
    return {
        "scenario": "friction-axis",
        "description": __doc__.strip().splitlines()[0],
        "runs": runs,
        "rms_error_ratio": {n: metric(runs, n, "rms_error_ratio") for n in controllers},
        "_traces": traces,
    }


def _plot(result: dict, path: str) -> None:
    plot_runs(result, path, title="friction-axis: play-dominated axis (Amara & Bordeneuve-Guibé, Fig. 9, 11)",
              window=(START, START + 3.0))


scenario("friction-axis", "a play-dominated axis where Amara & Bordeneuve-Guibé's velocity-scheduled inverse fits", _plot)(_run)
