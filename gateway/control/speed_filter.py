"""The TU/e report's speed controller (eq. 2.9): a PI followed by two second-order filters, Tustin at the
loop rate. G_high and G_low of §3.3 are two parameter sets of it."""

from __future__ import annotations

from gateway.config.schema import SpeedFilterConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.filters import biquad
from gateway.control.integrator import ClampedIntegral


class SpeedFilter:
    """u = F2(F1(kp·e + kp/Ti·∫e)), e = ω_ref − ωm; the integral by the trapezoid rule (Tustin) and
    clamped at integral_limit. The filters are discretised once at the nominal period dt."""

    def __init__(self, cfg: SpeedFilterConfig, dt: float):
        self.cfg = cfg
        w, z = cfg.omega, cfg.zeta
        self.filters = [biquad(w[0], z[0], w[1], z[1], dt), biquad(w[2], z[2], w[3], z[3], dt)]
        self.integral = ClampedIntegral(cfg.integral_limit)
        self._last_error: float | None = None

    def reset(self, torque: float = 0.0) -> None:
        self.integral.reset(torque)
        for f in self.filters:
            f.reset(torque)
        self._last_error = None

    def output(self, error: float, dt: float) -> float:
        c = self.cfg
        return self.filtered(c.kp * error + self.integral.add(c.kp / c.ti * self.trapezoid(error, dt)))

    def trapezoid(self, error: float, dt: float) -> float:
        """∫e over the last cycle by the trapezoid rule (and remember e for the next)."""
        prev = error if self._last_error is None else self._last_error
        self._last_error = error
        return 0.5 * (error + prev) * dt

    def filtered(self, u: float) -> float:
        """The PI's output through the two filters (unity static gain)."""
        for f in self.filters:
            u = f.step(u)
        return u

    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        return self.output(reference.velocity - feedback.motor_velocity, dt)
