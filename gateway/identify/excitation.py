"""The identification's motion: slow strokes about where the axis stands, then a small sine.

Phases (times from the start): hold `settle` s; strokes to ±amplitude, `reversals` of them
after the first; back to the start; hold; a sine of `sine_amplitude` at `sine_hz` for
`sine_cycles`; hold `settle` s. Sans-I/O: times in, references out.

Each stroke is shaped for the motor-side play (docs/algorithms.md, "The play from the motor
side"): it sets off briskly (`acceleration`, within the gap, where only the motor moves),
crosses the gap and pushes the load at the constant `speed`, and stops gently
(`deceleration`, below what the load's own friction would brake it by, so the load stays on the
flank instead of coasting into the gap), then dwells `dwell` s. The next stroke then leaves the
flank with the load at rest: the motor's travel to the other flank is the play.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gateway.control import Reference

STROKE, STOP, DWELL, RETURN = "stroke", "stop", "dwell", "return"
STROKE_PHASES = (STROKE, STOP, DWELL, RETURN)  # the strokes' part of the recording


@dataclass(frozen=True)
class ExcitationSettings:
    amplitude: float = 0.006  # rad, each side of the start
    speed: float = 0.0025  # rad/s while a stroke crosses the gap and pushes the load
    acceleration: float = 0.25  # rad/s², setting off (inside the gap)
    deceleration: float = 0.02  # rad/s², stopping (the load on the flank must brake faster by its friction)
    dwell: float = 0.4  # s at rest at each end
    reversals: int = 6
    sine_amplitude: float = 0.004  # rad
    sine_hz: float = 4.0
    sine_cycles: int = 12
    settle: float = 0.5  # s

    def __post_init__(self):
        for name in ("amplitude", "speed", "acceleration", "deceleration"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"excitation {name} must be positive")
        if self.ramp_distance > self.amplitude:
            raise ValueError(f"a stroke of {self.amplitude:g} rad at {self.speed:g} rad/s cannot start and stop "
                             f"({self.ramp_distance:g} rad): a smaller speed or a larger amplitude is needed")

    @property
    def ramp_distance(self) -> float:
        """The travel of one stroke's start and stop together."""
        v = self.speed
        return 0.5 * v * v / self.acceleration + 0.5 * v * v / self.deceleration

    @property
    def duration(self) -> float:
        return sum(seg.duration for seg in segments(self))


@dataclass(frozen=True)
class Segment:
    """Constant acceleration from (position, speed) for `duration` s."""
    duration: float
    position: float
    speed: float
    acceleration: float
    phase: str

    def at(self, tau: float) -> tuple[float, float, float]:
        return (self.position + self.speed * tau + 0.5 * self.acceleration * tau * tau,
                self.speed + self.acceleration * tau, self.acceleration)


def _stroke(s: ExcitationSettings, start: float, end: float, label: str = STROKE) -> list[Segment]:
    d = math.copysign(1.0, end - start)
    v = s.speed
    ta, td = v / s.acceleration, v / s.deceleration
    cruise = (abs(end - start) - (0.5 * v * ta + 0.5 * v * td)) / v
    p1 = start + d * 0.5 * v * ta
    p2 = p1 + d * v * cruise
    return [Segment(ta, start, 0.0, d * s.acceleration, label), Segment(cruise, p1, d * v, 0.0, label),
            Segment(td, p2, d * v, -d * s.deceleration, STOP if label == STROKE else label),
            Segment(s.dwell, end, 0.0, 0.0, DWELL if label == STROKE else label)]


def segments(s: ExcitationSettings) -> list[Segment]:
    """The whole motion, relative to where the axis stands at the start."""
    out = [Segment(s.settle, 0.0, 0.0, 0.0, "settle")]
    position = 0.0
    for k in range(s.reversals + 1):
        target = s.amplitude if k % 2 == 0 else -s.amplitude
        out += _stroke(s, position, target)
        position = target
    out += _stroke(s, position, 0.0, RETURN)[:-1]  # back to the start, without the dwell
    out.append(Segment(s.settle, 0.0, 0.0, 0.0, "hold"))
    w = 2.0 * math.pi * s.sine_hz
    out.append(_Sine(s.sine_cycles / s.sine_hz, s.sine_amplitude, w))
    out.append(Segment(s.settle, 0.0, 0.0, 0.0, "settle"))
    return out


@dataclass(frozen=True)
class _Sine:
    duration: float
    amplitude: float
    omega: float
    phase: str = "sine"

    def at(self, tau: float) -> tuple[float, float, float]:
        a, w = self.amplitude, self.omega
        return a * math.sin(w * tau), a * w * math.cos(w * tau), -a * w * w * math.sin(w * tau)


class Excitation:
    def __init__(self, s: ExcitationSettings):
        self.segments = segments(s)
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
        for seg in self.segments:
            if tau < seg.duration:
                return seg.at(max(tau, 0.0)), seg.phase
            tau -= seg.duration
        return (0.0, 0.0, 0.0), "done"
