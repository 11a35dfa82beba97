"""The identification's motion: slow reversals about where the axis stands, then a small sine.

Phases (times from the start): hold `settle` s; `reversals` slow strokes of ±amplitude at
`speed` (each reversal crosses the play with the load nearly still, which is what the play
measurement needs); hold; a sine of `sine_amplitude` at `sine_hz` for `sine_cycles` (its
accelerations are what the inertia fit needs); hold `settle` s. Sans-I/O: times in, references out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gateway.control import Reference


@dataclass(frozen=True)
class ExcitationSettings:
    amplitude: float = 0.01  # rad, each side of the start
    speed: float = 0.02  # rad/s during the strokes
    reversals: int = 6
    sine_amplitude: float = 0.004  # rad
    sine_hz: float = 4.0
    sine_cycles: int = 12
    settle: float = 0.5  # s

    @property
    def stroke_time(self) -> float:
        return 2.0 * self.amplitude / self.speed

    @property
    def duration(self) -> float:
        return self.settle * 3 + self.amplitude / self.speed * 2 + self.reversals * self.stroke_time + \
            self.sine_cycles / self.sine_hz


class Excitation:
    def __init__(self, s: ExcitationSettings):
        self.s = s
        self.centre: float | None = None
        self.t0 = 0.0

    def start(self, position: float, t: float) -> None:
        self.centre, self.t0 = position, t

    def phase(self, t: float) -> str:
        return self._at(t - self.t0)[1]

    def reference(self, t: float) -> Reference:
        if self.centre is None:
            return Reference()
        (p, v, a), _ = self._at(t - self.t0)
        return Reference(self.centre + p, v, a)

    def _at(self, tau: float) -> tuple[tuple[float, float, float], str]:
        s = self.s
        ramp = s.amplitude / s.speed  # from the centre to +amplitude
        if tau < s.settle:
            return (0.0, 0.0, 0.0), "settle"
        tau -= s.settle
        if tau < ramp:
            return (s.speed * tau, s.speed, 0.0), "reversals"
        tau -= ramp
        strokes = s.reversals * s.stroke_time
        if tau < strokes:
            k, within = divmod(tau, s.stroke_time)
            down = int(k) % 2 == 0
            p = s.amplitude - s.speed * within if down else -s.amplitude + s.speed * within
            return (p, -s.speed if down else s.speed, 0.0), "reversals"
        tau -= strokes
        end = s.amplitude if s.reversals % 2 == 0 else -s.amplitude  # where the strokes ended
        if tau < ramp:
            return (end - math.copysign(s.speed * tau, end), -math.copysign(s.speed, end), 0.0), "reversals"
        tau -= ramp
        if tau < s.settle:
            return (0.0, 0.0, 0.0), "hold"
        tau -= s.settle
        sine = s.sine_cycles / s.sine_hz
        if tau < sine:
            w = 2.0 * math.pi * s.sine_hz
            return (s.sine_amplitude * math.sin(w * tau), s.sine_amplitude * w * math.cos(w * tau),
                    -s.sine_amplitude * w * w * math.sin(w * tau)), "sine"
        tau -= sine
        return (0.0, 0.0, 0.0), "settle" if tau < s.settle else "done"
