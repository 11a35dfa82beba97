"""PID on motor position with velocity and acceleration feed-forward."""

from __future__ import annotations

from gateway.config import PidConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.integrator import IntegratingController


class PidPosition(IntegratingController):
    """u = kp·e + ki·∫e + kd·ė + velocity_ff·ω_ref + acceleration_ff·a_ref, e = θ_ref − θm.

    ė is the speed error ω_ref − ωm from the drive's velocity (no differentiation of a noisy
    position). The integral is clamped at integral_limit (N·m) against wind-up.
    """

    cfg: PidConfig

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        c = self.cfg
        e = reference.position - feedback.motor_position
        return (c.kp * e + self.integral.add(c.ki * e * dt) + c.kd * (reference.velocity - feedback.motor_velocity)
                + c.velocity_ff * reference.velocity + c.acceleration_ff * reference.acceleration)
