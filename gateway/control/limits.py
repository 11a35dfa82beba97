"""The last stage before the wire: torque magnitude and slew-rate limits."""

from __future__ import annotations

import math

from gateway.config import LimitsConfig


class TorqueLimiter:
    def __init__(self, cfg: LimitsConfig):
        self.max_torque, self.max_slew = cfg.max_torque, cfg.max_slew
        self.last = 0.0
        self.clipped = False

    def reset(self, torque: float = 0.0) -> None:
        self.last = max(-self.max_torque, min(self.max_torque, torque))

    def apply(self, torque: float, dt: float) -> float:
        """The bounded torque. A non-finite request is a caller error and raises ValueError."""
        if not math.isfinite(torque):
            raise ValueError(f"torque request is not finite: {torque!r}")
        step = self.max_slew * max(dt, 0.0)
        lo, hi = self.last - step, self.last + step
        out = max(-self.max_torque, min(self.max_torque, max(lo, min(hi, torque))))
        self.clipped = out != torque
        self.last = out
        return out
