"""TU/e report §3.3, "weak action": G_high under load, G_low near zero torque, blended by the motor
torque (eq. 3.1) so the loop gain drops while the gear crosses its play."""

from __future__ import annotations

from gateway.config.schema import SoftSwitchingConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.speed_filter import SpeedFilter


def switching_weight(torque: float, torque_min: float, torque_max: float) -> float:
    """v = 0 (|T| ≤ Tmin), (|T| − Tmin)/(Tmax − Tmin) between, 1 (|T| ≥ Tmax)."""
    x = (abs(torque) - torque_min) / (torque_max - torque_min)
    return 0.0 if x <= 0.0 else 1.0 if x >= 1.0 else x


class SoftSwitching:
    """Both controllers run on the same speed error every cycle; u = v·u_high + (1 − v)·u_low with v
    from the torque commanded last cycle. With tracking_time > 0 the integral of the controller
    that is used less follows the applied torque (back-calculation), so a controller that takes
    over does not bring a stale integral with it."""

    def __init__(self, cfg: SoftSwitchingConfig, dt: float):
        self.cfg = cfg
        self.high, self.low = SpeedFilter(cfg.high, dt), SpeedFilter(cfg.low, dt)
        self.weight = 1.0

    def reset(self, torque: float = 0.0) -> None:
        self.high.reset(torque)
        self.low.reset(torque)
        self.weight = switching_weight(torque, self.cfg.torque_min, self.cfg.torque_max)

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        e = reference.velocity - feedback.motor_velocity
        u_high, u_low = self.high.output(e, dt), self.low.output(e, dt)
        self.weight = v = switching_weight(feedback.last_torque, self.cfg.torque_min, self.cfg.torque_max)
        u = v * u_high + (1.0 - v) * u_low
        tt = self.cfg.tracking_time
        if tt > 0.0:
            k = min(1.0, dt / tt)
            self.high.integral.add(k * (1.0 - v) * (u - u_high))
            self.low.integral.add(k * v * (u - u_low))
        return u
