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
    """u = v·u_high + (1 − v)·u_low with v from the torque commanded last cycle.

    integral = "shared" (the default): one integral, of the blended gain v·kp_h/Ti_h + (1 − v)·kp_l/Ti_l,
    feeds both controllers, u_x = F_x(kp_x·e + I). The filters have unity static gain and are
    stable, so the loop has one state per equilibrium: nothing is left free while a controller
    is idle, and the state it takes over with is the one the applied torque defines.

    integral = "separate": the report's literal blend, each controller with its own integral. The
    idle one then keeps whatever offset it had (both integrate the same error, nothing pulls
    their difference back), and that offset decides which attractor the loop reaches. With
    tracking_time > 0 the integral of the controller used less follows the applied torque
    (back-calculation), which pulls the difference back at that rate."""

    def __init__(self, cfg: SoftSwitchingConfig, dt: float):
        self.cfg = cfg
        self.high, self.low = SpeedFilter(cfg.high, dt), SpeedFilter(cfg.low, dt)
        self.integral = self.high.integral  # shared: the high controller's integral is the one
        if cfg.integral == "shared":
            self.integral.limit = max(cfg.high.integral_limit, cfg.low.integral_limit)
        self.weight = 1.0

    def reset(self, torque: float = 0.0) -> None:
        self.high.reset(torque)
        self.low.reset(torque)
        self.weight = switching_weight(torque, self.cfg.torque_min, self.cfg.torque_max)

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        e = reference.velocity - feedback.motor_velocity
        self.weight = v = switching_weight(feedback.last_torque, self.cfg.torque_min, self.cfg.torque_max)
        if self.cfg.integral == "shared":
            h, lo = self.cfg.high, self.cfg.low
            area = self.high.trapezoid(e, dt)  # one integral: the low filter's own is not used
            i = self.integral.add((v * h.kp / h.ti + (1.0 - v) * lo.kp / lo.ti) * area)
            u_high, u_low = self.high.filtered(h.kp * e + i), self.low.filtered(lo.kp * e + i)
            return v * u_high + (1.0 - v) * u_low
        u_high, u_low = self.high.output(e, dt), self.low.output(e, dt)
        u = v * u_high + (1.0 - v) * u_low
        tt = self.cfg.tracking_time
        if tt > 0.0:
            k = min(1.0, dt / tt)
            self.high.integral.add(k * (1.0 - v) * (u - u_high))
            self.low.integral.add(k * v * (u - u_low))
        return u
