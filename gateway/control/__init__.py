"""Control laws. Each is sans-I/O: step(reference, feedback, dt) -> torque, with reset()."""

from gateway.control.base import AxisFeedback, Controller, Reference
from gateway.control.factory import make_controller
from gateway.control.limits import TorqueLimiter

__all__ = ["AxisFeedback", "Controller", "Reference", "make_controller", "TorqueLimiter"]
