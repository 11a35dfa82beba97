"""The controller registry: every control law an axis can run, in one place each.

A `ControllerKind` says everything about one law: its `type` tag in the configuration, its config
dataclass (the loader builds and validates it from the dataclass' field metadata), its builder,
whether it closes a position or a speed loop, and its extra configuration checks. The built-in
laws are listed below; a third-party package adds one without forking lashgate by declaring an
entry point in the group ``lashgate.controllers`` whose object is a ControllerKind::

    [project.entry-points."lashgate.controllers"]
    my_law = "my_package.law:KIND"

The configuration then takes ``[axis.NAME.controller] type = "my_law"`` like any built-in.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import entry_points
from typing import Any, Callable, Iterable, Literal

from gateway.config.schema import (
    FuzzyInverseConfig, LinuxCncConfig, PidConfig, PiObserverConfig, PiSpeedConfig, SoftSwitchingConfig,
    SpeedFilterConfig, TorqueInverseConfig,
)
from gateway.control.base import Controller

ENTRY_POINT_GROUP = "lashgate.controllers"


@dataclass(frozen=True)
class BuildContext:
    """What a builder may use besides its own configuration."""

    dt: float  # s, the loop period the law is discretised for
    load_encoder: bool  # the axis has a load encoder
    axis: Any  # the whole AxisConfig


@dataclass(frozen=True)
class ControllerKind:
    type: str  # the `type` tag in the configuration
    config: type  # a frozen dataclass with a `type: Literal[...]` field and documented fields
    build: Callable[[Any, BuildContext], Controller]
    loop: Literal["position", "speed"]  # what it controls: motor/load position, or motor speed
    summary: str = ""
    check: Callable[[Any], Iterable[tuple[str, str]]] | None = None  # (sub-key, message) per problem


class RegistryError(RuntimeError):
    """A controller plug-in that cannot be used (it names the entry point)."""


def _check_filters(c) -> Iterable[tuple[str, str]]:
    filters = {"": c} if c.type == "speed_filter" else {".high": c.high, ".low": c.low}
    for sub, f in filters.items():
        for name in ("omega", "zeta"):
            if len(getattr(f, name)) != 4:
                yield f"{sub}.{name}", f"expected 4 numbers (filters 1-2 and 3-4), got {len(getattr(f, name))}"
    if c.type == "soft_switching" and c.torque_max <= c.torque_min:
        yield ".torque_max", f"expected more than torque_min {c.torque_min:g} N·m, got {c.torque_max!r}"


def _check_table(c) -> Iterable[tuple[str, str]]:
    positions = [p.position for p in c.table]
    if any(b <= a for a, b in zip(positions, positions[1:])):
        yield ".table", "expected points in increasing position"


def _builtin() -> list[ControllerKind]:
    # imported here: the laws import the configuration package, which asks this registry
    from gateway.control.fuzzy_inverse import FuzzyInverse
    from gateway.control.linuxcnc import LinuxCncBacklash
    from gateway.control.pi_observer import PiObserver
    from gateway.control.pi_speed import PiSpeed
    from gateway.control.pid import PidPosition
    from gateway.control.soft_switching import SoftSwitching
    from gateway.control.speed_filter import SpeedFilter
    from gateway.control.torque_inverse import TorqueInverse

    return [
        ControllerKind("pid", PidConfig, lambda c, x: PidPosition(c), "position",
                       "PID on motor position with velocity and acceleration feed-forward"),
        ControllerKind("pi_speed", PiSpeedConfig, lambda c, x: PiSpeed(c), "speed", "PI on motor speed"),
        ControllerKind("pi_observer", PiObserverConfig, lambda c, x: PiObserver(c, x.dt), "speed",
                       "PI on motor speed plus the filtered shaft-torque estimate (strong action)"),
        ControllerKind("speed_filter", SpeedFilterConfig, lambda c, x: SpeedFilter(c, x.dt), "speed",
                       "PI with two second-order filters, Tustin at the loop rate", _check_filters),
        ControllerKind("soft_switching", SoftSwitchingConfig, lambda c, x: SoftSwitching(c, x.dt), "speed",
                       "two speed controllers blended by the motor torque (weak action)", _check_filters),
        ControllerKind("fuzzy_inverse", FuzzyInverseConfig, lambda c, x: FuzzyInverse(c, x.dt, x.load_encoder),
                       "position", "adaptive fuzzy backlash inverse in front of a PID"),
        ControllerKind("torque_inverse", TorqueInverseConfig,
                       lambda c, x: TorqueInverse(c, x.dt, x.load_encoder), "position",
                       "torque-scheduled backlash inverse in front of a PID"),
        ControllerKind("linuxcnc", LinuxCncConfig, lambda c, x: LinuxCncBacklash(c), "position",
                       "fixed compensation as LinuxCNC's BACKLASH, through a limited ramp", _check_table),
    ]


def _validated(kind: Any, where: str) -> ControllerKind:
    if not isinstance(kind, ControllerKind):
        raise RegistryError(f"{where}: expected a gateway.control.registry.ControllerKind, got {type(kind).__name__}")
    if not dataclasses.is_dataclass(kind.config):
        raise RegistryError(f"{where}: its config {kind.config!r} is not a dataclass")
    tag = kind.config.__dataclass_fields__.get("type")
    if tag is None or tag.default != kind.type:
        raise RegistryError(f"{where}: its config needs a field `type` defaulting to {kind.type!r}")
    if kind.loop not in ("position", "speed"):
        raise RegistryError(f"{where}: loop must be 'position' or 'speed', got {kind.loop!r}")
    return kind


@lru_cache(maxsize=1)
def controller_kinds() -> dict[str, ControllerKind]:
    """Every controller lashgate can run: the built-in ones, then those of installed plug-ins."""
    kinds = {k.type: k for k in _builtin()}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        where = f"entry point {ep.name!r} ({ep.value}) of group {ENTRY_POINT_GROUP}"
        try:
            loaded = ep.load()
        except Exception as exc:  # noqa: BLE001: a broken plug-in is reported, never half-loaded
            raise RegistryError(f"{where}: cannot load it: {type(exc).__name__}: {exc}") from exc
        kind = _validated(loaded, where)
        if kind.type in kinds:
            raise RegistryError(f"{where}: controller type {kind.type!r} is already registered")
        kinds[kind.type] = kind
    return kinds


def controller_kind(type_: str) -> ControllerKind:
    try:
        return controller_kinds()[type_]
    except KeyError:
        raise KeyError(f"no controller of type {type_!r} (known: {', '.join(controller_kinds())})") from None


def is_speed_loop(type_: str) -> bool:
    return controller_kind(type_).loop == "speed"


def make_controller(axis, dt: float) -> Controller:
    """The axis' control law, discretised for the loop period dt (s)."""
    c = axis.controller
    return controller_kind(c.type).build(c, BuildContext(dt, axis.encoder.has_load_encoder, axis))
