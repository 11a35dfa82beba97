"""What the gateway knows of one drive's feedback: alive counting, unwrapping, freshness. Sans-I/O.

The tracker takes FEEDBACK and LOAD_FEEDBACK frames in order and keeps the latest motor and load
positions (continuous, unwrapped), the motor speed and the drive's state. A frame whose alive
counter did not advance is dropped; two interleaved counters mean two senders for one node, and
from then on nothing of that node is taken. It decides nothing: it reports an encoder step its
speed does not explain, and the axis faults.
"""

from __future__ import annotations

from gateway.axis.watchdogs import encoder_jump
from gateway.protocol import DriveFeedback, DriveState, LoadFeedback
from gateway.protocol.alive import AliveCounter


class Unwrapper:
    """Continuous angle from one that wraps with the given span (0: never wraps)."""

    def __init__(self, span: float):
        self.span = span
        self._last: float | None = None
        self._offset = 0.0

    def __call__(self, angle: float) -> float:
        if self._last is not None and self.span:
            d = angle - self._last
            if d > self.span / 2:
                self._offset -= self.span
            elif d < -self.span / 2:
                self._offset += self.span
        self._last = angle
        return angle + self._offset


class FeedbackTracker:
    """One node's feedback. `period`: the cycle (feedback is sampled once a cycle, so the time
    between two samples is the alive counter's step times the period, not the arrival times')."""

    def __init__(self, position_span: float, load_position_span: float, period: float | None,
                 max_encoder_step: float, has_load_encoder: bool):
        self.period = period
        self.max_encoder_step = max_encoder_step
        self.has_load_encoder = has_load_encoder
        self.feedback_alive = AliveCounter()
        self.load_alive = AliveCounter()
        self._unwrap_motor = Unwrapper(position_span)
        self._unwrap_load = Unwrapper(load_position_span)
        self.motor_position = self.motor_velocity = 0.0
        self.load_position: float | None = None
        self.drive_state: DriveState | None = None
        self.last_feedback_t: float | None = None
        self._last_load_t: float | None = None
        self._last_load_speed: float | None = None
        self.fresh = False  # FEEDBACK taken since the last SYNC
        self.load_fresh = False  # LOAD_FEEDBACK taken since the last SYNC

    @property
    def duplicate_node(self) -> bool:
        """Two senders answer for this node: its values are no longer taken."""
        return self.feedback_alive.two_sources or self.load_alive.two_sources

    def _taken(self, counter: AliveCounter, alive: int) -> bool:
        return counter.take(alive) and not self.duplicate_node

    def take_feedback(self, fb: DriveFeedback, t: float, check_step: bool) -> tuple[bool, str | None]:
        """(taken, the reason of an unexplained motor encoder step or None). `check_step`: the
        axis is active, so a jump matters."""
        # the hottest path of the gateway (every FEEDBACK frame): encoder_jump's test written out first
        counter = self.feedback_alive
        first = counter.last is None
        if not self._taken(counter, fb.alive):
            return False, None
        position = self._unwrap_motor(fb.position)
        last_t = self.last_feedback_t
        jump = None
        if last_t is not None and check_step:
            dt = counter.step * self.period if self.period is not None and not first else t - last_t
            speed = 0.5 * (fb.velocity + self.motor_velocity)
            unexplained = position - self.motor_position - speed * max(dt, 0.0)
            if abs(unexplained) > self.max_encoder_step:
                jump = encoder_jump("motor", position - self.motor_position, speed, dt, self.max_encoder_step)
        self.motor_position = position
        self.motor_velocity = fb.velocity
        self.drive_state = fb.state
        self.last_feedback_t = t
        self.fresh = True
        return True, jump

    def take_load_feedback(self, lf: LoadFeedback, t: float, check_step: bool) -> tuple[bool, str | None]:
        """(taken, the reason of an unexplained load encoder step or None)."""
        counter = self.load_alive
        first = counter.last is None
        if not self._taken(counter, lf.alive):
            return False, None
        position = self._unwrap_load(lf.position)
        jump = None
        if self.load_position is not None and self._last_load_t is not None:
            # no speed is reported for the load: its last step, at constant speed, is what it explains
            dt = counter.step * self.period if self.period is not None and not first else t - self._last_load_t
            step = position - self.load_position
            if self._last_load_speed is not None and check_step:
                jump = encoder_jump("load", step, self._last_load_speed, dt, self.max_encoder_step)
            self._last_load_speed = step / dt if dt > 0.0 else None
        self.load_position = position
        self._last_load_t = t
        self.load_fresh = True
        return True, jump

    @property
    def complete(self) -> bool:
        """This cycle's feedback is all in (FEEDBACK, and LOAD_FEEDBACK where there is a load encoder)."""
        return self.fresh and (self.load_fresh or not self.has_load_encoder)

    def new_cycle(self) -> None:
        self.fresh = self.load_fresh = False
