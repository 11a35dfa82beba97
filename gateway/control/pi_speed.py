"""PI speed loop kp·(Ti·s + 1)/(Ti·s) on motor speed, as seed 001's controllers."""

from __future__ import annotations

from gateway.config import PiSpeedConfig
from gateway.control.base import AxisFeedback, Reference


class PiSpeed:
    def __init__(self, cfg: PiSpeedConfig):
        self.cfg = cfg
        self.integral = 0.0

    def reset(self, torque: float = 0.0) -> None:
        lim = self.cfg.integral_limit
        self.integral = max(-lim, min(lim, torque))

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        c = self.cfg
        e = reference.velocity - feedback.motor_velocity
        lim = c.integral_limit
        self.integral = max(-lim, min(lim, self.integral + c.kp / c.ti * e * dt))
        return c.kp * e + self.integral
