"""Build the controller an axis' [axis.NAME.controller] table names."""

from __future__ import annotations

from gateway.config import AxisConfig
from gateway.control.base import Controller
from gateway.control.fuzzy_inverse import FuzzyInverse
from gateway.control.linuxcnc import LinuxCncBacklash
from gateway.control.pi_observer import PiObserver
from gateway.control.pi_speed import PiSpeed
from gateway.control.pid import PidPosition
from gateway.control.soft_switching import SoftSwitching
from gateway.control.speed_filter import SpeedFilter
from gateway.control.torque_inverse import TorqueInverse


def make_controller(axis: AxisConfig, dt: float) -> Controller:
    """The axis' control law, discretised for the loop period dt (s)."""
    c = axis.controller
    load_encoder = axis.encoder.load_counts_per_rev > 0
    builders = {
        "pid": lambda: PidPosition(c),
        "pi_speed": lambda: PiSpeed(c),
        "pi_observer": lambda: PiObserver(c, dt),
        "speed_filter": lambda: SpeedFilter(c, dt),
        "soft_switching": lambda: SoftSwitching(c, dt),
        "fuzzy_inverse": lambda: FuzzyInverse(c, dt, load_encoder),
        "torque_inverse": lambda: TorqueInverse(c, dt, load_encoder),
        "linuxcnc": lambda: LinuxCncBacklash(c),
    }
    return builders[c.type]()
