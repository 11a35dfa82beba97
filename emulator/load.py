"""Load torques: disturbance steps and sines, and the rod-crank weight minus its spring balance
(Amara & Bordeneuve-Guibé; gateway.mechanics.gravity), as the arrays the physics kernel reads."""

from __future__ import annotations

import math

import numpy as np

from emulator import physics as ph
from gateway.config import LoadConfig


class LoadTorque:
    """Td(t) + Tg(θl): torque opposing positive load motion, in N·m."""

    def __init__(self, cfg: LoadConfig):
        g = cfg.gravity
        self.steps = np.array([(s.start, math.inf if s.end is None else s.end, s.torque) for s in cfg.steps],
                              dtype=float).reshape(-1, 3)
        self.sines = np.array([(s.start, s.amplitude, 2.0 * math.pi * s.frequency, s.phase) for s in cfg.sines],
                              dtype=float).reshape(-1, 4)
        self.gravity = (g.weight_torque, g.crank_offset, g.balance, g.spring_rate)

    def fill(self, p: np.ndarray) -> None:
        """Write the gravity parameters into a plant's parameter array."""
        p[ph.W], p[ph.CRANK_OFFSET], p[ph.BALANCE], p[ph.SPRING_RATE] = self.gravity

    def __call__(self, t: float, theta: float) -> float:
        p = np.zeros(ph.PLANT_PARAMS)
        self.fill(p)
        return float(ph.load_torque(p, self.steps, self.sines, t, theta))
