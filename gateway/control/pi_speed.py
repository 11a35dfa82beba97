"""PI speed loop kp·(Ti·s + 1)/(Ti·s) on motor speed, as seed 001's controllers."""

from __future__ import annotations

from gateway.config import PiSpeedConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.integrator import ClampedIntegral


class PiSpeed:
    def __init__(self, cfg: PiSpeedConfig):
        self.cfg = cfg
        self.integral = ClampedIntegral(cfg.integral_limit)

    def reset(self, torque: float = 0.0) -> None:
        self.integral.reset(torque)

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        c = self.cfg
        e = reference.velocity - feedback.motor_velocity
        return c.kp * e + self.integral.add(c.kp / c.ti * e * dt)
