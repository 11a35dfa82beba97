"""The identification's figures as a config fragment (TOML text) to merge into a machine config.

What the gateway believes, not what the emulator simulates: the measured play goes to every
compensator of the machine that has one (each [controllers.NAME] with a `play`, and the axis'
own controller when it is written inline), so appending the fragment changes the controllers.
With a load encoder the measured inertias and stiffness go to those compensators' `model` too
(their frictions stay as configured: the sine's friction terms are not trusted). Without one,
only the play (from the motor side) is set; the total inertia is a comment. On the emulator
these come within a few per cent of the truth (benchmarks/identify_grid.py).
"""

from __future__ import annotations

import math

from gateway.config import MachineConfig
from gateway.config.tables import controller_table


def compensators_with_play(cfg: MachineConfig, axis: str) -> dict[str, object]:
    """The TOML tables whose `play` the fragment sets, with their controllers' configs."""
    tables = {f"controllers.{name}": c for name, c in cfg.controllers.items() if hasattr(c, "play")}
    own = controller_table(cfg, axis)
    if hasattr(cfg.axes[axis].controller, "play") and own not in tables:
        tables[own] = cfg.axes[axis].controller
    return tables


def _model(result: dict) -> dict[str, float] | None:
    """The mechanics identified well enough to control with: both inertias and the stiffness
    (a load encoder's), else None."""
    load, j = result.get("load_encoder") or {}, result["inertia"]
    if not load.get("stiffness") or "motor_inertia" not in j or min(j["motor_inertia"], j["load_inertia"]) <= 0.0:
        return None
    return {"motor_inertia": j["motor_inertia"], "load_inertia": j["load_inertia"], "stiffness": load["stiffness"]}


def fragment(axis: str, result: dict, source: str, when: str, cfg: MachineConfig | None = None) -> str:
    load, motor, j = result.get("load_encoder"), result["motor_side"], result["inertia"]
    play = load["play"] if load else motor["play"]
    via = "the load encoder" if load else f"the motor side, over {motor['crossings']} crossings"
    tables = compensators_with_play(cfg, axis) if cfg is not None else {}
    model = _model(result)
    lines = [f"# lashgate identify: axis {axis}, {source}, {when}",
             f"# play {play:.4e} rad ({math.degrees(play):.3f}°) from {via}"
             + ("; inertias and stiffness from the sine" if model else "")]
    units = {"motor_inertia": "kg·m²", "load_inertia": "kg·m²", "stiffness": "N·m/rad"}
    for table, controller in tables.items():
        lines += [f"[{table}]", f"play = {play:.4e}  # rad"]
        if model and hasattr(controller, "model"):
            lines.append(f"[{table}.model]")
            lines += [f"{k} = {v:.5g}  # {units[k]}" for k, v in model.items()]
    if not tables:
        lines.append("# no compensator of this machine has a play to set")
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
