"""What the predicted shaft torque's reversals look like: how fast it reverses (its characteristic
frequency) and how strong its recent reversals were (the weakest excursion between two of them).

A torque inverse crosses the play at every reversal of the torque it predicts. Where the torque
reverses faster than the loop can place a crossing it fades back to the plain loop, unless every
recent reversal was a strong one: a regular fast motion (a tone, a small fast cue) whose crossings
the anticipation places in time, not broadband turbulence, among whose reversals there is always
one that barely passes the hysteresis and costs a crossing for nothing.
"""

from __future__ import annotations

import math
from collections import deque

from gateway.config.schema import TorqueInverseConfig
from gateway.control.filters import critically_damped

FREQUENCY_CUTOFF = 2.5  # the frequency estimate's low-pass, in units of max_torque_frequency
STRENGTH_MEMORY = 2.0  # how long a reversal counts, in units of fade_time
STRENGTH_COUNT = 3  # excursions within the memory that make a repeated motion (a washout's one or two do not)


class TorqueFrequency:
    """The characteristic angular frequency of a signal: rms of its rate over rms of its swing about
    its running mean, each an exponential average over `time` (a sine of ω gives ω where ω is well
    above 1/time and below `cutoff`). The signal first passes a critically damped second-order
    low-pass at `cutoff` whose own state gives the rate: what a reference's cycle-to-cycle jitter
    (a stream of steps, quantisation) adds lies far above it and is not counted. 0 until the
    signal has swung."""

    def __init__(self, time: float, cutoff: float):
        self.time, self.cutoff = time, cutoff
        self._y: float | None = None
        self._dy = 0.0
        self._mean = 0.0
        self._swing = 0.0  # mean square of (y − mean)
        self._rate = 0.0  # mean square of dy/dt

    @classmethod
    def of(cls, cfg: TorqueInverseConfig) -> "TorqueFrequency":
        """The estimate a torque inverse of this configuration runs."""
        return cls(cfg.fade_time, FREQUENCY_CUTOFF * cfg.max_torque_frequency)

    def step(self, x: float, dt: float) -> float:
        if self._y is None:
            self._y = self._mean = x
        e, self._dy = critically_damped(self._y - x, self._dy, self.cutoff, dt)  # the low-pass, input held
        self._y = x + e
        k = min(1.0, dt / self.time)
        self._mean += k * (self._y - self._mean)
        self._swing += k * ((self._y - self._mean) ** 2 - self._swing)
        self._rate += k * (self._dy * self._dy - self._rate)
        return math.sqrt(self._rate / self._swing) if self._swing > 1e-12 else 0.0


class ReversalStrength:
    """The weakest excursion of a signal between its recent reversals: a reversal is the signal
    passing `hysteresis` the other way of zero; an excursion is the largest |x| between two
    reversals; recent is within `memory` seconds. 0 while fewer than `count` excursions have ended
    within the memory: a signal that has not reversed repeatedly lately has shown no strength (the
    first excursion, which started wherever the signal stood, never counts)."""

    def __init__(self, hysteresis: float, memory: float, count: int = 1):
        self.hysteresis, self.memory, self.count = hysteresis, memory, count
        self._side = 0  # the sign the signal was last past hysteresis on (0: not yet)
        self._peak = 0.0  # the excursion under way
        self._seen = False  # a reversal has been seen: the excursion under way is a full one
        self._time = 0.0
        self._recent: deque[tuple[float, float]] = deque()  # (time of the reversal that ended it, excursion)
        self._weakest = 0.0  # the figure, recomputed only when the recent excursions change

    @classmethod
    def of(cls, cfg: TorqueInverseConfig) -> "ReversalStrength":
        """The figure a torque inverse of this configuration watches."""
        return cls(cfg.hysteresis, STRENGTH_MEMORY * cfg.fade_time, STRENGTH_COUNT)

    def step(self, x: float, dt: float) -> float:
        self._time += dt
        recent, changed = self._recent, False
        side = 1 if x > self.hysteresis else -1 if x < -self.hysteresis else 0
        if side and side != self._side:
            if self._side:  # a reversal: the excursion since the last one is complete
                if self._seen:
                    recent.append((self._time, self._peak))
                    changed = True
                self._seen = True
            self._side, self._peak = side, 0.0
        size = abs(x)
        if size > self._peak:
            self._peak = size
        while recent and recent[0][0] < self._time - self.memory:
            recent.popleft()
            changed = True
        if changed:
            self._weakest = min(p for _, p in recent) if len(recent) >= self.count else 0.0
        return self._weakest
