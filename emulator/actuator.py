"""The drive's torque loop: dead time, first-order lag, peak-torque saturation.

Tm = e^(−td·s) / (te·s + 1) · sat(Tref). The dead time is exact for commands that change at
frame arrivals: each new reference takes effect td after it arrived. The loop is stepped with
the plant by emulator.physics.advance; this class holds its state (an array the kernel updates)
and the references still waiting for their time.
"""

from __future__ import annotations

import math
import numpy as np

from emulator import physics as ph


class TorqueActuator:
    def __init__(self, delay: float, lag: float, peak_torque: float):
        self.delay, self.lag, self.peak = delay, lag, peak_torque
        self.queue = np.zeros((8, 2))  # (time, reference) rows waiting, the first `waiting` of them
        self.waiting = 0
        self.x: np.ndarray = np.zeros(ph.ACT_STATE)
        self.p = np.array([lag, peak_torque], dtype=float)
        self._decay_h: float | None = None
        self._decay = 0.0

    @property
    def torque(self) -> float:
        """Tm, the motor torque."""
        return float(self.x[ph.ACT_TORQUE])

    @property
    def reference(self) -> float:
        """The saturated reference now in effect."""
        return float(self.x[ph.ACT_REFERENCE])

    @property
    def saturated(self) -> bool:
        """The reference is clipped at the peak torque."""
        return bool(self.x[ph.ACT_SATURATED])

    def command(self, t: float, torque_ref: float) -> None:
        """A new torque reference arrived at time t."""
        n = self.waiting
        if n == self.queue.shape[0]:
            self.queue = np.concatenate([self.queue, np.zeros_like(self.queue)])
        self.queue[n, 0], self.queue[n, 1] = t + self.delay, torque_ref
        self.waiting = n + 1

    def cut(self) -> None:
        """Power stage off: torque is zero at once and pending references are dropped."""
        self.waiting = 0
        self.x[:] = 0.0

    def hold(self, torque: float) -> None:
        """Start in steady state at this torque (used to begin a run at equilibrium)."""
        self.waiting = 0
        self.x[ph.ACT_SATURATED] = 1.0 if abs(torque) > self.peak else 0.0
        self.x[ph.ACT_REFERENCE] = self.x[ph.ACT_TORQUE] = max(-self.peak, min(self.peak, torque))

    def decay(self, h: float) -> float:
        """exp(−h/te): the lag's factor over one sub-step."""
        if h != self._decay_h:
            self._decay_h, self._decay = h, math.exp(-h / self.lag) if self.lag > 0.0 else 0.0
        return self._decay

    def taken(self, n: int) -> None:
        """The kernel took the first n waiting references."""
        if n:
            left = self.waiting - n
            self.queue[:left] = self.queue[n:self.waiting]
            self.waiting = left
