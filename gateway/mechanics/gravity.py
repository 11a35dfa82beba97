"""The rod-crank weight minus its spring balance (Amara & Bordeneuve-Guibé), shared by the emulator's
load and the compensators' model of it.

    Tg(θ) = W·cos(θ0 + θ) − b·max(0, W·cos θ0 − k·θ)     N·m opposing positive motion

The first term is the cabin's weight on the crank at crank angle θ0 + θ. The second is the
balance springs: compression springs preloaded to carry the fraction b of the weight at mid
stroke (θ = 0); their torque falls by k per radian as the crank rises and grows as it falls.
A compression spring can only push: once the crank has risen past the angle where its preload
is spent (θ > W·cos θ0 / k), the spring leaves its seat and carries nothing. With k = 0 the
springs are an ideal constant-force balance.
"""

from __future__ import annotations

import math

from gateway.config.schema import GravityConfig

STANDARD_GRAVITY = 9.81  # m/s²: a cabin's weight torque is m·g·r


def crank_torque(w: float, offset: float, balance: float, spring_rate: float, theta: float) -> float:
    """Tg(θ) for weight torque W, crank offset θ0, balance b and spring rate k (plain Python on
    floats: the emulator compiles this same function into its physics kernel)."""
    if w == 0.0:
        return 0.0
    spring = w * math.cos(offset) - spring_rate * theta
    return w * math.cos(offset + theta) - balance * (spring if spring > 0.0 else 0.0)


class GravityTorque:
    """Tg(θ) of one axis' configuration (see the module's formula)."""

    def __init__(self, g: GravityConfig):
        self.w, self.offset, self.balance, self.k = g.weight_torque, g.crank_offset, g.balance, g.spring_rate
    def __call__(self, theta: float) -> float:
        return crank_torque(self.w, self.offset, self.balance, self.k, theta)
