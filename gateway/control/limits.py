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
        step = self.max_slew * (dt if dt > 0.0 else 0.0)
        lo, hi, limit = self.last - step, self.last + step, self.max_torque
        # the slew window about the last torque, then the magnitude (conditionals, not min/max: this
        # runs every cycle of every axis, on finite values)
        out = hi if torque > hi else lo if torque < lo else torque
        out = limit if out > limit else -limit if out < -limit else out
        self.clipped = out != torque
        self.last = out
        return out
