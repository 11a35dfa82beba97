"""TU/e report §2.1, "strong action": PI on motor speed plus Ucomp = K0·T̂/(tfilt·s + 1), T̂ the shaft
torque estimate, so the loop pushes back as soon as the shaft torque changes."""

from __future__ import annotations

from gateway.config.schema import PiObserverConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.filters import lag
from gateway.control.integrator import ClampedIntegral
from gateway.control.torque_observer import ShaftTorqueObserver


class PiObserver:
    def __init__(self, cfg: PiObserverConfig, dt: float):
        self.cfg = cfg
        self.observer = ShaftTorqueObserver(cfg.motor_inertia, cfg.filter_time, dt)
        self.compensation_filter = lag(cfg.filter_time, dt)
        self.integral = ClampedIntegral(cfg.integral_limit)
        self.compensation = 0.0

    def reset(self, torque: float = 0.0) -> None:
        # in steady state the shaft carries the torque: K0·T of it comes from the compensation
        k0 = self.cfg.observer_gain
        self.integral.reset(torque * (1.0 - k0))
        self.compensation_filter.reset(torque)
        self.observer.reset()
        self.compensation = k0 * torque

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        c = self.cfg
        e = reference.velocity - feedback.motor_velocity
        shaft = self.observer.step(feedback.last_torque, feedback.motor_velocity)
        self.compensation = c.observer_gain * self.compensation_filter.step(shaft)
        return c.kp * e + self.integral.add(c.kp / c.ti * e * dt) + self.compensation
