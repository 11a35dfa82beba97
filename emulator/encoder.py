"""Encoders: position quantised to counts, and the drive's filtered-difference velocity."""

from __future__ import annotations

import math


class Encoder:
    """An incremental encoder sampled by the drive. Angles are referred to the gearbox output."""

    def __init__(self, rad_per_count: float, velocity_filter: float = 0.0):
        self.q = rad_per_count
        self.tau = velocity_filter
        self._last_pos: float | None = None
        self._last_t = 0.0
        self.velocity = 0.0
        self.offset = 0.0  # rad added to what it reads: a fault injection (a slipped or jumping encoder)
        self.stuck_at: float | None = None  # a fault injection: the reading frozen at this value

    def quantise(self, angle: float) -> float:
        """What the encoder reads at this true angle (its offset, a fault injection, included)."""
        if self.stuck_at is not None:
            return self.stuck_at
        return math.floor((angle + self.offset) / self.q) * self.q

    def sample(self, angle: float, t: float) -> tuple[float, float]:
        """The quantised position and the filtered velocity estimate at time t."""
        pos = self.quantise(angle)
        if self._last_pos is not None and t > self._last_t:
            dt = t - self._last_t
            raw = (pos - self._last_pos) / dt
            a = 1.0 - math.exp(-dt / self.tau) if self.tau > 0.0 else 1.0
            self.velocity += a * (raw - self.velocity)
        self._last_pos, self._last_t = pos, t
        return pos, self.velocity

    def preset(self, angle: float, velocity: float, t: float) -> None:
        """Start in steady state at this angle and speed."""
        self._last_pos, self._last_t, self.velocity = self.quantise(angle), t, velocity
