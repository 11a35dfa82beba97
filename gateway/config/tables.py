"""Where a configured object is written in a machine file (for the fragments lashgate writes)."""

from __future__ import annotations

from gateway.config.schema import MachineConfig


def controller_table(cfg: MachineConfig, axis: str) -> str:
    """The TOML table of an axis' controller: the [controllers.NAME] it names, or its own inline
    [axis.AXIS.controller]."""
    own = cfg.axes[axis].controller
    name = next((n for n, c in cfg.controllers.items() if c == own), None)
    return f"controllers.{name}" if name is not None else f"axis.{axis}.controller"
