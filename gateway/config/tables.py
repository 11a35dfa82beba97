"""Where a configured object is written in a machine file (for the fragments lashgate writes)."""

from __future__ import annotations

from gateway.config.schema import MachineConfig


def shared_controller(cfg: MachineConfig, axis: str) -> str | None:
    """The NAME of the [controllers.NAME] an axis runs as it is, or None for a controller of its
    own (inline, or a named one with the axis' own keys laid over it)."""
    own = cfg.axes[axis].controller
    return next((n for n, c in cfg.controllers.items() if c == own), None)


def controller_table(cfg: MachineConfig, axis: str) -> str:
    """The TOML table of an axis' controller: the [controllers.NAME] it names, or its own
    [axis.AXIS.controller]."""
    name = shared_controller(cfg, axis)
    return f"controllers.{name}" if name is not None else f"axis.{axis}.controller"


def layering_advice(*tables: str) -> list[str]:
    """How a fragment that sets these tables goes onto a machine (comment lines, without '#')."""
    return ["lay it over the machine (a file with base = the machine file, then this), or append it to a",
            "machine file that writes no " + " or ".join(f"[{t}]" for t in tables) + " of its own"]
