"""The identification's figures as a config fragment (TOML text) to lay over a machine config.

What the gateway believes of the axis measured, not what the emulator simulates. Each gearbox has
its own play, so the fragment is the axis' own: its controller becomes the [controllers.NAME] it
ran with the measured play laid over it ([axis.AXIS.controller] with base = "NAME"), so the other
axes keep theirs, and the axis' model (what its encoder cross-check believes) takes the measured
play. With a load encoder the measured inertias and stiffness go to the controller's `model` and
the axis' model too. The load's Coulomb friction, from the step of the loop's torque where a
stroke meets the flank (the motor side: with or without a load encoder), goes to the controller's
`model` as well: with it the default torque inverse gives the true model's figures on plants with
a third and three times the model's friction (benchmarks/identify_then_compensate.py). The other
frictions stay as configured (the sine's friction terms are not trusted). Without a load encoder
the total inertia is a comment. On the emulator the plays, inertias and stiffness come within a
few per cent of the truth, the load's friction within 5 % on the identify grid and 10 % on plants
further off (benchmarks/identify_grid.py).
"""

from __future__ import annotations

import math

from gateway.config import MachineConfig
from gateway.config.tables import layering_advice, shared_controller


def _model(result: dict) -> dict[str, float] | None:
    """The mechanics identified well enough to control with: both inertias and the stiffness
    (a load encoder's), else None."""
    load, j = result.get("load_encoder") or {}, result["inertia"]
    if not load.get("stiffness") or "motor_inertia" not in j or min(j["motor_inertia"], j["load_inertia"]) <= 0.0:
        return None
    return {"motor_inertia": j["motor_inertia"], "load_inertia": j["load_inertia"], "stiffness": load["stiffness"]}


def fragment(axis: str, result: dict, source: str, when: str, cfg: MachineConfig) -> str:
    load, motor, j = result.get("load_encoder"), result["motor_side"], result["inertia"]
    play = load["play"] if load else motor["play"]
    via = "the load encoder" if load else f"the motor side, over {motor['crossings']} crossings"
    model = _model(result)
    lines = [f"# lashgate identify: axis {axis}, {source}, {when}",
             f"# play {play:.4e} rad ({math.degrees(play):.3f}°) from {via}"
             + ("; inertias and stiffness from the sine" if model else ""), "# this axis' own:"]
    lines += [f"# {line}" for line in layering_advice(f"axis.{axis}.controller", f"axis.{axis}.model")]
    units = {"motor_inertia": "kg·m²", "load_inertia": "kg·m²", "stiffness": "N·m/rad", "backlash": "rad"}
    controller, shared = cfg.axes[axis].controller, shared_controller(cfg, axis)
    if hasattr(controller, "play"):
        lines.append(f"[axis.{axis}.controller]")
        if shared is not None:
            lines.append(f'base = "{shared}"  # the controller the axis ran, with its own play')
        lines.append(f"play = {play:.4e}  # rad")
        friction = motor.get("load_coulomb")
        if (model or friction is not None) and hasattr(controller, "model"):
            lines.append(f"[axis.{axis}.controller.model]")
            lines += [f"{k} = {v:.5g}  # {units[k]}" for k, v in (model or {}).items()]
            if friction is not None:
                lines.append(f"load_coulomb = {friction:.4g}  # N·m, the torque's step on meeting the flank "
                             f"(configured: {controller.model.load_coulomb:.4g})")
        others = [n for n, c in cfg.controllers.items() if hasattr(c, "play") and n != shared]
        if others:
            lines.append(f"# another compensator on this axis ({', '.join(others)}): base = its name, the same play")
    else:
        lines.append(f"# the axis' controller ({controller.type}) has no play to set")
    configured = cfg.axes[axis].model
    believed = {k: getattr(configured, k) for k in ("motor_inertia", "load_inertia", "stiffness")}
    believed |= (model or {}) | {"backlash": play}
    lines.append(f"[axis.{axis}.model]  # what the gateway's encoder cross-check believes")
    lines += [f"{k} = {v:.5g}  # {units[k]}" for k, v in believed.items()]
    if load:
        lines.append(f"# motor-side play {motor['play']:.4e} rad over {motor['crossings']} crossings" if "play" in motor
                     else f"# motor-side play: not measured ({motor['error']})")
        if not model:
            lines.append("# stiffness: not identified (the sine did not load the gear enough): no model is set")
    else:
        lines.append(f"# total inertia in contact ≈ {j['total_inertia']:.3g} kg·m² (no load encoder: the split "
                     "between motor and load, and the stiffness, are not identified)")
    lines.append(f"# for the emulator's twin of this machine: [axis.{axis}.plant.shaft] backlash = {play:.4e}")
    return "\n".join(lines) + "\n"
