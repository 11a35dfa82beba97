"""The rod-crank weight minus its spring balance (Amara & Bordeneuve-Guibé), shared by the emulator's load and the
compensators' model of it."""

from __future__ import annotations

import math

from gateway.config.schema import GravityConfig


class GravityTorque:
    """Tg(θ) = W·cos(θ0 + θ) − b·(W·cos θ0 − k·θ), N·m opposing positive motion."""

    def __init__(self, g: GravityConfig):
        self.w, self.offset, self.balance, self.k = g.weight_torque, g.crank_offset, g.balance, g.spring_rate
        self._w_cos0 = g.weight_torque * math.cos(g.crank_offset)

    def __call__(self, theta: float) -> float:
        if not self.w:
            return 0.0
        return self.w * math.cos(self.offset + theta) - self.balance * (self._w_cos0 - self.k * theta)
