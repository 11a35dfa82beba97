"""Discrete linear filters from continuous transfer functions, by Tustin (bilinear) at a fixed step;
and the exact step of a critically damped second-order system."""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np


def critically_damped(x: float, v: float, w: float, dt: float) -> tuple[float, float]:
    """(x, x') after dt of x'' = −ω²·x − 2ω·x', exactly: (x₀ + (x₀' + ωx₀)t)·e^(−ωt)."""
    decay = math.exp(-w * dt)
    c = v + w * x
    return (x + c * dt) * decay, (v - w * c * dt) * decay


def tustin(num, den, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Discrete (b, a) in powers of z⁻¹, a[0] = 1, of the continuous num(s)/den(s) (coefficients
    highest power first, as numpy.polyval), by s = (2/dt)·(z − 1)/(z + 1)."""
    num, den = np.atleast_1d(np.asarray(num, float)), np.atleast_1d(np.asarray(den, float))
    n = max(len(num), len(den)) - 1
    num, den = np.pad(num, (n + 1 - len(num), 0)), np.pad(den, (n + 1 - len(den), 0))
    k = 2.0 / dt

    def mapped(p: np.ndarray) -> np.ndarray:
        out = np.zeros(n + 1)
        for i, c in enumerate(p):  # c·s^(n−i)
            power = n - i
            out += c * k ** power * np.asarray(_basis(n, power))  # (n + 1 coefficients, as out)
        return out

    b, a = mapped(num), mapped(den)
    return b / a[0], a / a[0]


@lru_cache(maxsize=None)
def _basis(n: int, power: int) -> tuple[float, ...]:
    """(z − 1)^power·(z + 1)^(n − power), highest power first: what s^power maps to over (z + 1)^n
    (the same few for every filter, so kept: a machine's controllers design dozens of filters)."""
    return tuple(np.polymul(_pow(np.array([1.0, -1.0]), power), _pow(np.array([1.0, 1.0]), n - power)))


def _pow(p: np.ndarray, e: int) -> np.ndarray:
    out = np.array([1.0])
    for _ in range(e):
        out = np.polymul(out, p)
    return out


def frequency_response(b, a, omega, dt: float) -> np.ndarray:
    """b(z)/a(z) at z = e^(jωdt)."""
    z = np.exp(1j * np.asarray(omega) * dt)
    return np.polyval(b[::-1], 1 / z) / np.polyval(a[::-1], 1 / z)


class DiscreteFilter:
    """y = b(z⁻¹)/a(z⁻¹)·x in transposed direct form II, one sample per step()."""

    def __init__(self, b, a):
        self.b, self.a = [float(v) for v in b], [float(v) for v in a]
        self.state = [0.0] * (len(self.a) - 1)
        self.dc_gain = sum(self.b) / sum(self.a)
        self._order = len(self.state)

    @classmethod
    def from_continuous(cls, num, den, dt: float) -> "DiscreteFilter":
        return cls(*tustin(num, den, dt))

    def reset(self, x: float = 0.0) -> None:
        """The steady state under a constant input x."""
        y = self.dc_gain * x
        n = len(self.state)
        self.state = [sum(self.b[k] * x - self.a[k] * y for k in range(i + 1, n + 1)) for i in range(n)]

    def step(self, x: float) -> float:
        """The output for input x (one sample on). The orders the controllers run are unrolled (the
        same arithmetic, in the same order, as the general form)."""
        order = self._order
        if order == 1:
            return self._step_first(x)
        if order == 2:
            return self._step_second(x)
        return self._step_any(x)

    def _step_first(self, x: float) -> float:
        b, a, s = self.b, self.a, self.state
        y = b[0] * x + s[0]
        s[0] = b[1] * x - a[1] * y + 0.0
        return y

    def _step_second(self, x: float) -> float:
        b, a, s = self.b, self.a, self.state
        y = b[0] * x + s[0]
        s[0] = b[1] * x - a[1] * y + s[1]
        s[1] = b[2] * x - a[2] * y + 0.0
        return y

    def _step_any(self, x: float) -> float:
        b, a, s = self.b, self.a, self.state
        n = len(s)
        y = b[0] * x + (s[0] if s else 0.0)
        for i in range(n):
            s[i] = b[i + 1] * x - a[i + 1] * y + (s[i + 1] if i + 1 < n else 0.0)
        return y


def lag(time_constant: float, dt: float) -> DiscreteFilter:
    """1/(τ·s + 1)."""
    return DiscreteFilter.from_continuous([1.0], [time_constant, 1.0], dt)


def biquad(omega_num: float, zeta_num: float, omega_den: float, zeta_den: float, dt: float) -> DiscreteFilter:
    """(s²/ω1² + 2ζ1·s/ω1 + 1)/(s²/ω2² + 2ζ2·s/ω2 + 1), unit gain at DC."""
    return DiscreteFilter.from_continuous([1 / omega_num ** 2, 2 * zeta_num / omega_num, 1.0],
                                          [1 / omega_den ** 2, 2 * zeta_den / omega_den, 1.0], dt)
