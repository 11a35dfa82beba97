"""The static shaft torque the model misses, learnt from what the position loop holds.

The springs are set for one cabin: a pilot heavier or lighter than that, a passenger, a spring that
has lost some preload, leave a weight the model's Tg(θ) does not hold. The loop holds it, in its
integral, and the gear rests on the flank that weight says, whatever the model predicts. A torque
inverse that schedules its crossings on the model's torque alone then crosses the play for torque
reversals that never happen (the cabin's weight keeps the gear on one flank), and its load-side
estimate of the play, which sorts the samples onto flanks by the sign of the model's torque, puts
samples of one flank on both.

The estimate integrates what the loop added to the feed-forward, with a time constant well above
the loop's integral time (a slow outer integral: at the loop's 20 rad/s crossover a 2 s one adds
1/40 of gain), bounded; the controller adds it to the torque it predicts, and so to its
feed-forward, its twist offset and the load-side torque of its play estimate, and the loop's
integral gives back what the feed-forward now carries. After a reset the time constant grows from
FASTEST with the time since (a memory that grows until it reaches `time`), so that a weight the
loop already holds at the start is learnt within a second, before the play estimate has sorted
many samples by it. Sans-I/O: step() takes the loop's output of the last cycle and the period.
"""

from __future__ import annotations

import math

FASTEST = 0.25  # s: the time constant right after a reset (the default machine's loop integral time)


class StaticTorque:
    def __init__(self, time: float, limit: float):
        """`time` (s, 0: off): the integration's time constant; `limit` (N·m): the bound on |value|."""
        if time < 0.0 or limit < 0.0:
            raise ValueError("the static torque's time and limit must be >= 0")
        self.time, self.limit = time, limit
        self.value = 0.0  # N·m, what the model misses, in the sense of the predicted shaft torque
        self._elapsed = 0.0  # s since the reset

    def reset(self) -> None:
        self.value = self._elapsed = 0.0

    def step(self, loop_output: float | None, dt: float) -> float:
        """The estimate after the loop added `loop_output` (N·m; None before its first cycle)."""
        if self.time > 0.0 and loop_output is not None and math.isfinite(loop_output) and dt > 0.0:
            self._elapsed += dt
            time = min(self.time, max(FASTEST, self._elapsed))
            v = self.value + min(1.0, dt / time) * loop_output
            self.value = v if -self.limit <= v <= self.limit else math.copysign(self.limit, v)
        return self.value
