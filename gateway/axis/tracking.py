"""What the gateway knows of one drive's feedback: alive counting, unwrapping, freshness. Sans-I/O.

The tracker takes FEEDBACK and LOAD_FEEDBACK frames in order and keeps the latest motor and load
positions (continuous, unwrapped), the motor speed and the drive's state. A frame whose alive
counter did not advance is dropped; two interleaved counters mean two senders for one node, and
from then on nothing of that node is taken. It decides nothing: it reports an encoder step its
speed does not explain, and the axis faults.
"""

from __future__ import annotations

from collections import deque

from gateway.axis.watchdogs import encoder_jump
from gateway.config.schema import AxisModelConfig, DriveConfig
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


def acceleration_bound(model: AxisModelConfig, drive: DriveConfig) -> tuple[float, float]:
    """The most the motor and the load can accelerate (rad/s², output-referred): the drive's peak
    torque on the motor, and on either side a shaft torque up to twice it (a twist overshoots a
    torque step twice, and an impact at the end of the play stays below that on these gears), so
    3·peak/J. Generous on purpose: it only widens the encoder step check over sample intervals
    longer than the nominal one, where it cannot tell a jump from motion the samples did not see."""
    peak = 3.0 * drive.peak_torque
    return peak / model.motor_inertia, peak / model.load_inertia


# SYNC times kept: a frame is timed by the SYNCs it answers up to this many cycles behind the last one
# (0.5 s at 500 Hz, beyond any feedback timeout worth having; with fewer, a drive answering a hold-up's
# backlog 16 cycles behind was timed by the nominal period, though those SYNCs had gone out late)
SYNC_HISTORY = 256


class FeedbackTracker:
    """One node's feedback. `period`: the cycle (feedback is sampled at each SYNC, so the time
    between two samples is the span of the SYNC intervals the alive counter's step covers, not the
    arrival times'; the SYNC times come with new_cycle)."""

    def __init__(self, position_span: float, load_position_span: float, period: float | None,
                 max_encoder_step: float, has_load_encoder: bool, max_acceleration: tuple[float, float] = (0.0, 0.0),
                 feedback_period: float | None = None):
        self.period = period
        self.max_encoder_step = max_encoder_step
        # the most the motor and the load can accelerate (rad/s², acceleration_bound): over a sample
        # interval longer than the one feedback comes at when nothing is late (feedback_period, by
        # default the period), speed changes the samples do not show
        self.max_motor_acceleration, self.max_load_acceleration = max_acceleration
        self.feedback_period = feedback_period if feedback_period is not None else period
        self.has_load_encoder = has_load_encoder
        self.feedback_alive = AliveCounter()
        self.load_alive = AliveCounter()
        self._unwrap_motor = Unwrapper(position_span)
        self._unwrap_load = Unwrapper(load_position_span)
        self.motor_position = self.motor_velocity = 0.0
        # the motor's acceleration between its last two samples, over the time between them (rad/s²)
        self.motor_acceleration = 0.0
        self.load_position: float | None = None
        self.drive_state: DriveState | None = None
        self.last_feedback_t: float | None = None
        self._last_load_t: float | None = None
        # the load's last speed, by the SYNC-timed and by the nominal sample interval (rad/s)
        self._last_load_speed: tuple[float, float] | None = None
        self._motor_velocity_at_load = 0.0  # the motor's speed when the last load sample was taken
        self._last_load_interval = (0.0, 0.0)  # the interval the load's last speed was measured over, and the usual one
        self.fresh = False  # FEEDBACK taken since the last SYNC
        self.load_fresh = False  # LOAD_FEEDBACK taken since the last SYNC
        self._syncs: deque[float] = deque(maxlen=SYNC_HISTORY)  # when the last SYNCs went out
        self._sync_count = 0  # SYNCs sent so far: the last one's index is this minus one
        self._answered: dict[str, int] = {}  # stream -> index of the SYNC its last frame answered
        # the most SYNCs that had gone out after the one a frame answered, when it came, while the
        # axis controlled: a drive (or a host) that answers cycles late runs the loop on old samples
        self.answer_lag_max = 0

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
        if not self._taken(counter, fb.alive):
            return False, None
        position = self._unwrap_motor(fb.position)
        last_t = self.last_feedback_t
        jump = None
        dt = self._sample_interval("motor", counter.step, 0.0 if last_t is None else t - last_t, check_step)
        if last_t is not None and check_step:
            speed = 0.5 * (fb.velocity + self.motor_velocity)
            step = position - self.motor_position
            if abs(step - speed * max(dt, 0.0)) > self.max_encoder_step:
                nominal = self._nominal_interval(counter.step, dt)
                # both ends' speeds are known: motion between them departs from their mean by at most a·T²/4
                longest, usual = max(dt, nominal), self._usual_interval(counter.step, dt)
                slack = 0.25 * self.max_motor_acceleration * max(longest * longest - usual * usual, 0.0)
                jump = self._unexplained("motor", step, ((speed, dt), (speed, nominal)), slack)
        self.motor_acceleration = (fb.velocity - self.motor_velocity) / dt if last_t is not None and dt > 0.0 else 0.0
        self.motor_position = position
        self.motor_velocity = fb.velocity
        self.drive_state = fb.state
        self.last_feedback_t = t
        self.fresh = True
        return True, jump

    def take_load_feedback(self, lf: LoadFeedback, t: float, check_step: bool) -> tuple[bool, str | None]:
        """(taken, the reason of an unexplained load encoder step or None)."""
        counter = self.load_alive
        if not self._taken(counter, lf.alive):
            return False, None
        position = self._unwrap_load(lf.position)
        jump = None
        dt = self._sample_interval("load", counter.step, 0.0 if self._last_load_t is None else t - self._last_load_t,
                                   check_step)
        if self.load_position is not None and self._last_load_t is not None:
            # no speed is reported for the load: its last step, at constant speed, is what it explains
            step = position - self.load_position
            nominal = self._nominal_interval(counter.step, dt)
            longest, usual = max(dt, nominal), self._usual_interval(counter.step, dt)
            last_speed = self._last_load_speed
            if (last_speed is not None and check_step
                    and abs(step - last_speed[0] * max(dt, 0.0)) > self.max_encoder_step):  # the usual case first
                # over a long interval (a host held up within the feedback timeout) the load's speed
                # changes: by what the motor's did since the last load sample (they turn together
                # through the gear), half of it on average over the interval
                gain = 0.5 * (self.motor_velocity - self._motor_velocity_at_load)
                # the last speed is the mean over the last interval: the speed at any moment of this one
                # differs from it by at most a·(that interval + the time since), a·(P·T + T²/2) over it
                before, before_usual = self._last_load_interval
                slack = self.max_load_acceleration * max(
                    before * longest + 0.5 * longest * longest - (before_usual * usual + 0.5 * usual * usual), 0.0)
                jump = self._unexplained("load", step, ((last_speed[0], dt), (last_speed[1], nominal),
                                                        (last_speed[0] + gain, dt), (last_speed[1] + gain, nominal)),
                                         slack)
            self._last_load_speed = (step / dt, step / nominal) if dt > 0.0 and nominal > 0.0 else None
            self._last_load_interval = (longest, usual)
        self.load_position = position
        self._last_load_t = t
        self._motor_velocity_at_load = self.motor_velocity
        self.load_fresh = True
        return True, jump

    @property
    def complete(self) -> bool:
        """This cycle's feedback is all in (FEEDBACK, and LOAD_FEEDBACK where there is a load encoder)."""
        return self.fresh and (self.load_fresh or not self.has_load_encoder)

    def _nominal_interval(self, step: int, measured: float) -> float:
        """The sample interval if every SYNC had gone out on time: the alive step times the period."""
        return step * self.period if self.period is not None else measured

    def _usual_interval(self, step: int, measured: float) -> float:
        """The sample interval when nothing is late: the alive step times the feedback period."""
        return step * self.feedback_period if self.feedback_period is not None else measured

    def _unexplained(self, which: str, step: float, hypotheses, slack: float) -> str | None:
        """The reason of an encoder jump, or None: a step that the speed explains over one of the
        sample intervals that may be true ((speed, interval) each) is motion. The SYNCs' send
        times give one; a host that held the gateway up between a tick and its SYNC's send makes
        them wrong, and the nominal period gives the other. Motion between them explains it too.
        `slack`: what the axis' acceleration can add over an interval longer than the nominal one."""
        unexplained = [step - v * max(dt, 0.0) for v, dt in hypotheses]
        if (min(unexplained) <= 0.0 <= max(unexplained)
                or min(abs(u) for u in unexplained) <= self.max_encoder_step + slack):
            return None
        v, dt = min(hypotheses, key=lambda h: abs(step - h[0] * max(h[1], 0.0)))
        return encoder_jump(which, step, v, dt, self.max_encoder_step, slack)

    def _sample_interval(self, which: str, step: int, arrivals: float, active: bool) -> float:
        """Time between the samples of two frames of one stream (`which`: "motor" or "load") whose
        alive counters are `step` apart. A drive answers each SYNC once, in order, so this frame
        answers the SYNC `step` after the one the last frame answered (never one not sent yet): the
        time between those two SYNCs, however late or bunched they went out, and however late the
        drive answers. Without a period (no alive counter), the arrivals' interval; with too few
        SYNCs known, the nominal period times the step. `active`: the axis controls, so how late
        the frame came (answer_lag_max) matters. A SYNC a drive never answered shifts the match by
        one SYNC for good: in steady cycles the intervals stay right, and the lag counts one more."""
        if self.period is None:
            return arrivals
        latest = self._sync_count - 1
        before = self._answered.get(which)
        now = latest if before is None else min(before + step, latest)
        self._answered[which] = now
        if active and latest - now > self.answer_lag_max:
            self.answer_lag_max = latest - now
        if before is None or now <= before or latest - before >= len(self._syncs):
            return step * self.period
        syncs = self._syncs
        return syncs[now - latest - 1] - syncs[before - latest - 1]

    def new_cycle(self, sync_t: float | None = None) -> None:
        """A new cycle; `sync_t`: when its SYNC went out (the drives sample at it)."""
        self.fresh = self.load_fresh = False
        if sync_t is not None:
            self._syncs.append(sync_t)
            self._sync_count += 1
