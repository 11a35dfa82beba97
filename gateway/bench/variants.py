"""Small, named changes to a machine configuration that scenarios combine."""

from __future__ import annotations

import dataclasses
from contextlib import contextmanager
from contextvars import ContextVar

from gateway.config import AxisConfig, MachineConfig, load_preset

# the drive profile the bench's machines speak (None: each preset's own); `lashgate bench --profile`
BENCH_PROFILE: ContextVar[str | None] = ContextVar("bench_profile", default=None)
# the user's machine for the scenarios that take one (None: their own); `lashgate bench --config`
BENCH_MACHINE: ContextVar[MachineConfig | None] = ContextVar("bench_machine", default=None)
# the seed the motions are drawn with (0: the canonical library); `lashgate bench --seed`
BENCH_SEED: ContextVar[int] = ContextVar("bench_seed", default=0)


@contextmanager
def _set(var: ContextVar, value):
    token = var.set(value)
    try:
        yield
    finally:
        var.reset(token)


def bench_profile(name: str | None):
    return _set(BENCH_PROFILE, name)


def bench_machine(cfg: MachineConfig | None):
    return _set(BENCH_MACHINE, cfg)


def bench_seed(seed: int):
    return _set(BENCH_SEED, seed)


def preset(name: str) -> MachineConfig:
    """A preset for a scenario, on the bench's drive profile when one is set."""
    cfg = load_preset(name)
    profile = BENCH_PROFILE.get()
    return cfg if profile is None else with_profile(cfg, profile)


def with_profile(cfg: MachineConfig, profile: str) -> MachineConfig:
    """Every axis' drive on this profile (a profile without a load encoder loses it)."""
    from gateway.protocol.profiles import profile as lookup

    p = lookup(profile)

    def change(a: AxisConfig) -> AxisConfig:
        a = dataclasses.replace(a, drive=dataclasses.replace(a.drive, profile=profile))
        if not p.load_encoder:
            a = dataclasses.replace(a, encoder=dataclasses.replace(a.encoder, load_counts_per_rev=0))
        return a
    return map_axes(cfg, change)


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


def with_balance(cfg: MachineConfig, balance: float) -> MachineConfig:
    """The springs set to carry this share of the weight at mid-stroke, on the plant and in every
    controller's model of it alike (a setting of the machine, not a mismatch): below 1 the motors
    hold the rest, a standing torque that keeps the gear on one flank."""
    def told(c):
        g = getattr(c, "gravity", None)
        return c if g is None else dataclasses.replace(c, gravity=dataclasses.replace(g, balance=balance))

    def change(a: AxisConfig) -> AxisConfig:
        load = dataclasses.replace(a.load, gravity=dataclasses.replace(a.load.gravity, balance=balance))
        return dataclasses.replace(a, load=load, controller=told(a.controller))
    cfg = map_axes(cfg, change)
    return dataclasses.replace(cfg, controllers={n: told(c) for n, c in cfg.controllers.items()})


def only_axis(cfg: MachineConfig, name: str) -> MachineConfig:
    """The machine reduced to one axis."""
    return dataclasses.replace(cfg, axes={name: cfg.axes[name]})


def with_drive(cfg: MachineConfig, **changes) -> MachineConfig:
    return map_axes(cfg, lambda a: dataclasses.replace(a, drive=dataclasses.replace(a.drive, **changes)))
