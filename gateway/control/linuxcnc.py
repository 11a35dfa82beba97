"""Fixed backlash compensation as LinuxCNC applies a joint's BACKLASH: the motor-side reference is
the load reference plus ±play/2 by the sign of the commanded velocity, reached through a ramp
limited in velocity and acceleration (so a reversal is not a position step). A play table by
position, linearly interpolated, replaces the single value where given (LinuxCNC's screw
compensation file plays that role)."""

from __future__ import annotations

import bisect

from gateway.config.schema import LinuxCncConfig
from gateway.control.base import AxisFeedback, Reference
from gateway.control.compensated import CompensatedPosition
from gateway.control.ramp import RampFollower


class LinuxCncBacklash(CompensatedPosition):
    def __init__(self, cfg: LinuxCncConfig):
        super().__init__(cfg.loop)
        self.cfg = cfg
        self._positions = [p.position for p in cfg.table]
        self._plays = [p.play for p in cfg.table]
        self.offset = self.offset_rate = 0.0
        self.ramp = RampFollower()
        self.side = 0
        self._primed = False

    def reset_shaper(self) -> None:
        self.ramp.reset(self.offset)
        self.offset_rate = 0.0
        self._primed = False

    def play_at(self, position: float) -> float:
        xs, ys = self._positions, self._plays
        if not xs:
            return self.cfg.play
        if position <= xs[0]:
            return ys[0]
        if position >= xs[-1]:
            return ys[-1]
        i = bisect.bisect_right(xs, position)
        f = (position - xs[i - 1]) / (xs[i] - xs[i - 1])
        return ys[i - 1] + f * (ys[i] - ys[i - 1])

    def shape(self, reference: Reference, feedback: AxisFeedback, dt: float) -> tuple[Reference, float]:
        if reference.velocity:
            self.side = 1 if reference.velocity > 0.0 else -1
        target = 0.5 * self.play_at(reference.position) * self.side
        if not self._primed:  # a run that starts in steady state starts on its flank
            self.ramp.reset(target)
            self._primed = True
        c = self.cfg
        self.ramp.step(target, c.max_velocity, c.max_acceleration, dt)
        self.offset, self.offset_rate = self.ramp.position, self.ramp.velocity
        accel = self.ramp.acceleration
        rate = self.offset_rate
        return Reference(reference.position + self.offset, reference.velocity + rate,
                         reference.acceleration + accel), 0.0
