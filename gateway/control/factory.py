"""Build the controller an axis' [axis.NAME.controller] table names."""

from __future__ import annotations

from gateway.config import AxisConfig
from gateway.control.base import Controller
from gateway.control.pi_speed import PiSpeed
from gateway.control.pid import PidPosition

_BY_TYPE = {"pid": PidPosition, "pi_speed": PiSpeed}


def make_controller(axis: AxisConfig) -> Controller:
    return _BY_TYPE[axis.controller.type](axis.controller)
