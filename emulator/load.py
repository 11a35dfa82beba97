"""Load torques: disturbance steps and sines, and the rod-crank weight minus its spring balance
(Amara & Bordeneuve-Guibé)."""

from __future__ import annotations

import math

from gateway.config import LoadConfig
from gateway.mechanics.gravity import GravityTorque


class LoadTorque:
    """Td(t) + Tg(θl): torque opposing positive load motion, in N·m."""

    def __init__(self, cfg: LoadConfig):
        self.gravity = GravityTorque(cfg.gravity)
        self.w = cfg.gravity.weight_torque
        self.steps = [(s.start, math.inf if s.end is None else s.end, s.torque) for s in cfg.steps]
        self.sines = [(s.start, s.amplitude, 2.0 * math.pi * s.frequency, s.phase) for s in cfg.sines]
        self.timed = bool(self.steps or self.sines)

    def disturbance(self, t: float) -> float:
        total = 0.0
        for start, end, torque in self.steps:
            if start <= t < end:
                total += torque
        for start, amplitude, w, phase in self.sines:
            if t >= start:
                total += amplitude * math.sin(w * (t - start) + phase)
        return total

    def __call__(self, t: float, theta: float) -> float:
        if self.timed:
            return self.disturbance(t) + self.gravity(theta)
        return self.gravity(theta) if self.w else 0.0
