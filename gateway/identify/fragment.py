"""The identification's figures as a config fragment (TOML text) to merge into a machine config.

What the gateway believes, not what the emulator simulates: the measured play goes to every
compensator of the machine that has one (each [controllers.NAME] with a `play`, and the axis'
own controller when it is written inline), so appending the fragment changes the controllers.
The play (from the load encoder where there is one, else from the motor side) comes within a
few per cent of the truth on the emulator; the other side's play, the stiffness and the inertias
are written as comments, the last two with the errors measured on the emulator: figures to look
at, not yet figures to control with.
"""

from __future__ import annotations

import math

from gateway.config import MachineConfig
from gateway.config.tables import controller_table


def compensators_with_play(cfg: MachineConfig, axis: str) -> list[str]:
    """The TOML tables whose `play` the fragment sets."""
    tables = [f"controllers.{name}" for name, c in cfg.controllers.items() if hasattr(c, "play")]
    own = controller_table(cfg, axis)
    if hasattr(cfg.axes[axis].controller, "play") and own not in tables:
        tables.append(own)
    return tables


def fragment(axis: str, result: dict, source: str, when: str, cfg: MachineConfig | None = None) -> str:
    load, motor, j = result.get("load_encoder"), result["motor_side"], result["inertia"]
    play = load["play"] if load else motor["play"]
    via = "the load encoder" if load else f"the motor side, over {motor['crossings']} crossings"
    tables = compensators_with_play(cfg, axis) if cfg is not None else []
    lines = [f"# lashgate identify: axis {axis}, {source}, {when}",
             f"# play {play:.4e} rad ({math.degrees(play):.3f}°) from {via}; the other figures are estimates "
             "(see `lashgate identify --help`)"]
    for table in tables:
        lines += [f"[{table}]", f"play = {play:.4e}  # rad"]
    if not tables:
        lines.append("# no compensator of this machine has a play to set")
    if load:
        lines.append(f"# motor-side play {motor['play']:.4e} rad over {motor['crossings']} crossings" if "play" in motor
                     else f"# motor-side play: not measured ({motor['error']})")
        ks = load.get("stiffness")
        lines.append(f"# model stiffness ≈ {ks:.4g} N·m/rad (rough: up to twice the truth on the emulator)" if ks else
                     "# stiffness: not identified (the sine did not load the gear enough)")
        lines.append(f"# model inertia ≈ motor {j['motor_inertia']:.3g} + load {j['load_inertia']:.3g} kg·m² "
                     "(rough: motor +19..43 %, load +9..27 % on the emulator)")
    else:
        lines.append(f"# total inertia in contact ≈ {j['total_inertia']:.3g} kg·m² (rough)")
    lines.append(f"# for the emulator's twin of this machine: [axis.{axis}.plant.shaft] backlash = {play:.4e}")
    return "\n".join(lines) + "\n"
