"""Small, named changes to a machine configuration that scenarios combine."""

from __future__ import annotations

import dataclasses

from gateway.config import AxisConfig, MachineConfig


def map_axes(cfg: MachineConfig, fn) -> MachineConfig:
    """The machine with fn(axis config) applied to every axis."""
    return dataclasses.replace(cfg, axes={n: fn(a) for n, a in cfg.axes.items()})


def with_shaft(cfg: MachineConfig, **changes) -> MachineConfig:
    def change(a: AxisConfig) -> AxisConfig:
        shaft = dataclasses.replace(a.plant.shaft, **changes)
        return dataclasses.replace(a, plant=dataclasses.replace(a.plant, shaft=shaft))
    return map_axes(cfg, change)


def with_controller(cfg: MachineConfig, controller) -> MachineConfig:
    """Every axis under this controller (a config object, or the name of a [controllers.NAME] table)."""
    if isinstance(controller, str):
        controller = cfg.controllers[controller]
    return map_axes(cfg, lambda a: dataclasses.replace(a, controller=controller))


def only_axis(cfg: MachineConfig, name: str) -> MachineConfig:
    """The machine reduced to one axis."""
    return dataclasses.replace(cfg, axes={name: cfg.axes[name]})


def with_drive(cfg: MachineConfig, **changes) -> MachineConfig:
    return map_axes(cfg, lambda a: dataclasses.replace(a, drive=dataclasses.replace(a.drive, **changes)))
