"""The linear part of an axis' loop as polynomials in s, from its configuration.

Everything the nonlinearity sees is built from the actuator A(s) = e^(−td·s)/(te·s + 1) and the
controller's feedback law written as a speed-loop transfer function G(s) (torque per rad/s of
motor speed; a position loop's C(s) becomes G = C/s). Frequency responses use the exact delay;
root counts use a Padé approximant of it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gateway.config import AxisConfig, ControllerConfig

P = np.polynomial.polynomial  # coefficient arrays here are lowest power first
PADE_ORDER = 6


class NotLinear(ValueError):
    """The controller is not linear time-invariant, so a describing-function analysis does not apply."""


def _pi(kp: float, ti: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([kp, kp * ti]), np.array([0.0, ti])


def _biquad(w1: float, z1: float, w2: float, z2: float) -> tuple[np.ndarray, np.ndarray]:
    return np.array([1.0, 2 * z1 / w1, 1 / w1 ** 2]), np.array([1.0, 2 * z2 / w2, 1 / w2 ** 2])


def _mul(*tfs):
    num, den = np.array([1.0]), np.array([1.0])
    for n, d in tfs:
        num, den = P.polymul(num, n), P.polymul(den, d)
    return num, den


def pade(delay: float, order: int = PADE_ORDER) -> tuple[np.ndarray, np.ndarray]:
    """e^(−delay·s) ≈ num/den (diagonal Padé)."""
    if delay <= 0.0:
        return np.array([1.0]), np.array([1.0])
    c = [math.factorial(2 * order - k) * math.factorial(order) /
         (math.factorial(2 * order) * math.factorial(k) * math.factorial(order - k)) for k in range(order + 1)]
    num = np.array([c[k] * (-delay) ** k for k in range(order + 1)])
    den = np.array([c[k] * delay ** k for k in range(order + 1)])
    return num, den


def speed_controller(c: ControllerConfig) -> tuple[np.ndarray, np.ndarray]:
    """G(s) of the feedback part (reference shaping and feed-forward do not enter the loop)."""
    if c.type == "pi_speed":
        return _pi(c.kp, c.ti)
    if c.type == "speed_filter":
        w, z = c.omega, c.zeta
        return _mul(_pi(c.kp, c.ti), _biquad(w[0], z[0], w[1], z[1]), _biquad(w[2], z[2], w[3], z[3]))
    loop = c.loop if c.type in ("fuzzy_inverse", "torque_inverse", "linuxcnc") else c
    if loop.type == "pid":  # u = kp·e + ki·∫e + kd·ė on position: G = C/s = (kd·s² + kp·s + ki)/s²
        return np.array([loop.ki, loop.kp, loop.kd]), np.array([0.0, 0.0, 1.0])
    raise NotLinear(f"controller type {c.type!r} is not linear time-invariant (soft switching blends two "
                    "controllers by the torque); analyse its parts, e.g. g_high and g_low")


@dataclass
class Loop:
    """Polynomials of the loop around the shaft of one axis."""

    jm: float
    jl: float
    cm: float
    cl: float
    delay: float
    lag: float
    controller: ControllerConfig

    @classmethod
    def of(cls, axis: AxisConfig, controller: ControllerConfig | None = None) -> "Loop":
        p, d = axis.plant, axis.drive
        return cls(p.motor_inertia, p.load_inertia, p.motor_viscous, p.load_viscous, d.delay, d.lag,
                   controller or axis.controller)

    def actuated_controller(self, delay: tuple[np.ndarray, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
        """A(s)·G(s) with the given delay factor; the PI with observer closes its extra loop here."""
        c = self.controller
        an, ad = _mul(delay, (np.array([1.0]), np.array([1.0, self.lag])))
        if c.type == "pi_observer":
            # u = G·(−ωm) + K0·L²·(Tm − Jm·s·ωm), L = 1/(tf·s + 1), Tm = A·u
            gn, gd = _pi(c.kp, c.ti)
            l2 = P.polypow(np.array([1.0, c.filter_time]), 2)
            k0 = c.observer_gain
            num = P.polymul(an, P.polyadd(P.polymul(gn, l2), k0 * c.motor_inertia * P.polymul(np.array([0.0, 1.0]), gd)))
            den = P.polymul(gd, P.polysub(P.polymul(ad, l2), k0 * an))
            return num, den
        gn, gd = speed_controller(c)
        return P.polymul(an, gn), P.polymul(ad, gd)

    def polynomials(self) -> tuple[np.ndarray, np.ndarray]:
        """H(s) = num/den with the Padé delay: θd = −H·Ts (docs/algorithms.md §5)."""
        agn, agd = self.actuated_controller(pade(self.delay))
        motor = np.array([self.cm, self.jm])
        load = np.array([self.cl, self.jl])
        d1 = P.polyadd(P.polymul(motor, agd), agn)  # (Jm·s + cm)·AGd + AGn
        num = P.polyadd(P.polymul(agd, load), d1)
        den = P.polymul(P.polymul(np.array([0.0, 1.0]), d1), load)
        return num, den

    def response(self, omega: np.ndarray) -> np.ndarray:
        """H(jω), with the exact delay."""
        s = 1j * np.asarray(omega, float)
        agn, agd = self.actuated_controller((np.array([1.0]), np.array([1.0])))
        ag = P.polyval(s, agn) / P.polyval(s, agd) * np.exp(-self.delay * s)
        return (1.0 / (self.jm * s + self.cm + ag) + 1.0 / (self.jl * s + self.cl)) / s
