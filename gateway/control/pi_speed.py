"""PI speed loop kp·(Ti·s + 1)/(Ti·s) on motor speed, as the TU/e report's controllers."""

from __future__ import annotations

from gateway.config import PiSpeedConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.integrator import IntegratingController


class PiSpeed(IntegratingController):
    cfg: PiSpeedConfig

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        c = self.cfg
        e = reference.velocity - feedback.motor_velocity
        return c.kp * e + self.integral.add(c.kp / c.ti * e * dt)
