"""The built-in motion cue: per axis an offset plus a sum of sines, faded in by a raised cosine.

Position, velocity and acceleration come from the closed form, so feed-forwards see the exact
derivatives. A speed cue is the same with rad/s in place of rad.
"""

from __future__ import annotations

import math

from gateway.config import CueConfig, MachineConfig
from gateway.control.base import Reference


class AxisCue:
    def __init__(self, cfg: CueConfig):
        self.cfg = cfg
        self.sines = [(s.amplitude, 2.0 * math.pi * s.frequency, s.phase, math.sin(s.phase)) for s in cfg.sines]

    def _fade(self, t: float) -> tuple[float, float, float]:
        T = self.cfg.fade_in
        if t <= 0.0:
            return 0.0, 0.0, 0.0
        if T <= 0.0 or t >= T:
            return 1.0, 0.0, 0.0
        w = math.pi / T
        return 0.5 - 0.5 * math.cos(w * t), 0.5 * w * math.sin(w * t), 0.5 * w * w * math.cos(w * t)

    def __call__(self, t: float) -> Reference:
        s = ds = dds = 0.0
        for a, w, ph, sin_ph in self.sines:
            x = w * t + ph
            sin_x = math.sin(x)
            s += a * (sin_x - sin_ph)  # starts at zero: the fade then keeps it smooth
            ds += a * w * math.cos(x)
            dds -= a * w * w * sin_x
        f, df, ddf = self._fade(t)
        value = f * s
        rate = df * s + f * ds
        accel = ddf * s + 2.0 * df * ds + f * dds
        off = self.cfg.offset
        if self.cfg.kind == "speed":
            return Reference(position=0.0, velocity=off + value, acceleration=rate)
        return Reference(position=off + value, velocity=rate, acceleration=accel)


class MotionCue:
    """References for every axis of a machine from its [axis.NAME.cue] tables."""

    def __init__(self, cfg: MachineConfig):
        self.axes = {name: AxisCue(ax.cue) for name, ax in cfg.axes.items()}

    def reference(self, axis: str, t: float) -> Reference:
        return self.axes[axis](t)
