"""The drive's torque loop: dead time, first-order lag, peak-torque saturation.

Tm = e^(−td·s) / (te·s + 1) · sat(Tref). The dead time is exact for commands that change at
frame arrivals: each new reference takes effect td after it arrived.
"""

from __future__ import annotations

import math
from collections import deque


class TorqueActuator:
    def __init__(self, delay: float, lag: float, peak_torque: float):
        self.delay, self.lag, self.peak = delay, lag, peak_torque
        self._pending: deque[tuple[float, float]] = deque()
        self.reference = 0.0  # the saturated reference now in effect
        self.saturated = False
        self.torque = 0.0  # Tm, the motor torque
        self._decay_h = None
        self._decay = 0.0

    def command(self, t: float, torque_ref: float) -> None:
        """A new torque reference arrived at time t."""
        self._pending.append((t + self.delay, torque_ref))

    def cut(self) -> None:
        """Power stage off: torque is zero at once and pending references are dropped."""
        self._pending.clear()
        self.reference = self.torque = 0.0
        self.saturated = False

    def hold(self, torque: float) -> None:
        """Start in steady state at this torque (used to begin a run at equilibrium)."""
        self._pending.clear()
        self.saturated = abs(torque) > self.peak
        self.reference = self.torque = max(-self.peak, min(self.peak, torque))

    def advance(self, t: float, h: float) -> float:
        """Advance the loop by one sub-step ending at time t; return the motor torque."""
        pending = self._pending
        while pending and pending[0][0] <= t + 1e-12:
            ref = pending.popleft()[1]
            self.saturated = abs(ref) > self.peak
            self.reference = max(-self.peak, min(self.peak, ref))
        if self.lag <= 0.0:
            self.torque = self.reference
        else:
            if h != self._decay_h:
                self._decay_h, self._decay = h, math.exp(-h / self.lag)
            self.torque = self.reference + (self.torque - self.reference) * self._decay
        return self.torque
