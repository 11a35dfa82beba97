"""A backlash compensator in front of a position loop: it turns the load reference yd into a
motor-side reference zd (and optionally a feed-forward torque); a PID on motor position follows zd."""

from __future__ import annotations

from gateway.config.schema import PidConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.pid import PidPosition


class CompensatedPosition:
    """Subclasses implement shape(); `motor_reference` is what the loop followed last cycle and
    `loop_output` what it added to the feed-forward then (N·m; None before the first cycle)."""

    def __init__(self, loop: PidConfig):
        self.loop = PidPosition(loop)
        self.motor_reference = Reference()
        self.loop_output: float | None = None

    def reset(self, torque: float = 0.0) -> None:
        self.loop.reset(torque)
        self.loop_output = None
        self.reset_shaper()

    def reset_shaper(self) -> None:
        pass

    def shape(self, reference: Reference, feedback: AxisFeedback, dt: float) -> tuple[Reference, float]:
        """(motor-side reference, feed-forward torque in N·m)."""
        raise NotImplementedError

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        self.motor_reference, feedforward = self.shape(reference, feedback, dt)
        self.loop_output = self.loop.step(self.motor_reference, feedback, dt)
        return self.loop_output + feedforward

