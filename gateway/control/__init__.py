"""Control laws. Each is sans-I/O: step(reference, feedback, dt) -> torque, with reset()."""

from gateway.control.base import AxisFeedback, Controller, Reference
from gateway.control.registry import ControllerKind, controller_kinds, make_controller
from gateway.control.limits import TorqueLimiter

__all__ = ["AxisFeedback", "Controller", "ControllerKind", "Reference", "controller_kinds", "make_controller",
           "TorqueLimiter"]
