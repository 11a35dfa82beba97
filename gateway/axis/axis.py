"""One axis of the gateway: its feedback, watchdogs, state machine, controller and limits. Sans-I/O.

The pieces are in their own modules: `tracking` (alive counting, unwrapping, freshness),
`watchdogs` (pure functions returning a fault's reason), `cross_check` (motor against load
encoder), `states` (the transition table). The axis wires them: inputs update the tracker and
fire transitions; `control()` computes the cycle's command.

Every path to FAULT ends in zero torque: feedback silence longer than watchdog.feedback_timeout,
a drive that reports Fault or sends an EMCY, a drive that leaves Enabled on its own, a drive
that does not enable in time, a following error beyond watchdog.max_position_error (position
loops) or watchdog.max_speed_error (speed loops), an encoder that jumps (a position step its
reported speed does not explain), motor and load encoders that disagree (one stuck or
slipping), two senders of one node's feedback, and a controller output that is not a finite
number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gateway.axis import watchdogs
from gateway.axis.cross_check import EncoderCrossCheck
from gateway.axis.states import AxisEvent, AxisState, AxisStateMachine
from gateway.axis.tracking import FeedbackTracker, acceleration_bound
from gateway.config import AxisConfig
from gateway.config.schema import AxisModelConfig
from gateway.control import AxisFeedback, Controller, Reference, TorqueLimiter
from gateway.control.registry import is_speed_loop
from gateway.protocol import DriveFeedback, DriveState, Emergency, LoadFeedback, TorqueCommand
from gateway.protocol.alive import AliveCounter


@dataclass
class AxisStats:
    feedback: int = 0
    load_feedback: int = 0
    commands: int = 0
    missed_cycles: int = 0
    emergencies: int = 0
    peak_torque: float = 0.0
    error_sq_sum: float = 0.0
    error_peak: float = 0.0
    error_samples: int = 0
    fault_reasons: list[str] = field(default_factory=list)
    feedback_alive: AliveCounter = field(default_factory=AliveCounter)  # FEEDBACK's counter
    load_alive: AliveCounter = field(default_factory=AliveCounter)  # LOAD_FEEDBACK's counter

    @property
    def feedback_alive_gaps(self) -> int:
        return self.feedback_alive.gaps

    @property
    def feedback_lost(self) -> int:
        """FEEDBACK frames missing, by the alive counter (a gap of k counts k − 1)."""
        return self.feedback_alive.lost

    @property
    def stale_feedback(self) -> int:
        """Frames dropped because their alive counter did not advance (duplicates, late, hung)."""
        return self.feedback_alive.stale + self.load_alive.stale

    @property
    def rms_error(self) -> float:
        return math.sqrt(self.error_sq_sum / self.error_samples) if self.error_samples else 0.0


class Axis:
    def __init__(self, name: str, cfg: AxisConfig, controller: Controller,
                 position_span: float = 0.0, load_position_span: float = 0.0, period: float | None = None,
                 command_delay: float = 0.0, feedback_period: float | None = None):
        """`period`: the cycle, where feedback answers SYNC (None: feedback is timed by arrival);
        `feedback_period`: the interval between two feedbacks when nothing is late (absent: the period)."""
        self.name, self.cfg, self.node = name, cfg, cfg.node
        self.period = period
        self.controller = controller
        self.limiter = TorqueLimiter(cfg.limits)
        # the mechanics as the gateway believes them (never the emulator's plant)
        self.model = cfg.model if cfg.model is not None else AxisModelConfig.of_plant(cfg.plant)
        self.speed_loop = is_speed_loop(cfg.controller.type)
        self.has_load_encoder = cfg.encoder.has_load_encoder
        self.stats = AxisStats()
        self.machine = AxisStateMachine(self.stats.fault_reasons)
        self.feedback = FeedbackTracker(position_span, load_position_span, period,
                                        cfg.watchdog.max_encoder_step, self.has_load_encoder,
                                        acceleration_bound(self.model, cfg.drive), feedback_period)
        self.feedback.feedback_alive, self.feedback.load_alive = self.stats.feedback_alive, self.stats.load_alive
        self.cross_check = EncoderCrossCheck(self.model, cfg.drive, self.encoder_disagreement_limit,
                                             cfg.watchdog.encoder_disagreement_time, command_delay)
        self.reference = Reference()  # the reference the controller followed last cycle
        self.approach = 0.0  # offset from the commanded reference still to be closed (rad or rad/s)
        self.torque = 0.0
        self.error = 0.0  # tracking error of the controlled variable, last enabled cycle
        self._since: float | None = None  # when enabling (or a run already enabled) started
        self._reset_pending = False
        self._alive = 0
        self._last_control_cycle: float | None = None
        self._prepare = getattr(self.controller, "prepare", None)  # see prepare()
        self.commanded = False  # COMMAND sent since the last SYNC

    # ----------------------------------------------------------- what it knows
    @property
    def state(self) -> AxisState:
        return self.machine.state

    @property
    def fault_reason(self) -> str | None:
        return self.machine.fault_reason

    @property
    def active(self) -> bool:
        return self.machine.state in (AxisState.ENABLING, AxisState.ENABLED)

    # what the feedback tracker holds, read through the axis
    @property
    def motor_position(self) -> float:
        """Rad at the output, unwrapped."""
        return self.feedback.motor_position

    @property
    def motor_velocity(self) -> float:
        """Rad/s at the output."""
        return self.feedback.motor_velocity

    @property
    def load_position(self) -> float | None:
        """Rad, unwrapped; None without a load encoder."""
        return self.feedback.load_position

    @property
    def drive_state(self) -> DriveState | None:
        """The drive's last reported DriveState, or None."""
        return self.feedback.drive_state

    @property
    def last_feedback_t(self) -> float | None:
        """When the last FEEDBACK was taken."""
        return self.feedback.last_feedback_t

    @property
    def fresh(self) -> bool:
        """FEEDBACK taken since the last SYNC."""
        return self.feedback.fresh

    @property
    def feedback_lag_max(self) -> int:
        """The most cycles a feedback frame came behind the SYNC it answered."""
        return self.feedback.answer_lag_max

    @property
    def duplicate_node(self) -> bool:
        """Two senders answer for this node: its values are no longer taken."""
        return self.feedback.duplicate_node

    @property
    def ready(self) -> bool:
        """This cycle's feedback is complete and no command has been sent for it yet."""
        return self.feedback.complete and not self.commanded

    @property
    def encoder_disagreement_limit(self) -> float:
        wd, model = self.cfg.watchdog, self.model
        if wd.max_encoder_disagreement is not None:
            return wd.max_encoder_disagreement
        return model.backlash + 0.5 * self.cfg.limits.max_torque / model.stiffness

    # ------------------------------------------------------------ requests
    def request_enable(self, t: float) -> None:
        if self.machine.fire(AxisEvent.ENABLE):
            self._since = t

    def request_disable(self) -> None:
        if self.machine.fire(AxisEvent.DISABLE):
            self.torque = 0.0

    def request_reset(self) -> None:
        """Clear this axis' fault, and the drive's (also one left latched from an earlier session)."""
        if self.state == AxisState.FAULT or (self.state == AxisState.DISABLED and self.drive_state == DriveState.FAULT):
            self._reset_pending = True

    def start_enabled(self, torque: float, t: float) -> None:
        """Begin a run already enabled at this torque (a run that starts in steady state)."""
        if not self.machine.fire(AxisEvent.START_ENABLED):
            return
        self._since, self.feedback.drive_state = t, DriveState.ENABLED
        self.controller.reset(torque)
        self.limiter.reset(torque)
        self.torque = torque
        self._mark_twist()

    def fault(self, reason: str) -> None:
        self.machine.fire(AxisEvent.FAULT, reason)
        self.torque = 0.0
        self.limiter.reset(0.0)

    # ------------------------------------------------------------- inputs
    def on_feedback(self, fb: DriveFeedback, t: float) -> None:
        self.stats.feedback += 1
        state = self.machine.state
        active = state is AxisState.ENABLED or state is AxisState.ENABLING
        if self._took(*self.feedback.take_feedback(fb, t, active)) and self.active:
            reason = watchdogs.drive_report(self.machine.state is AxisState.ENABLED, fb.state, fb.watchdog_tripped)
            if reason is not None:
                self.fault(reason)

    def on_load_feedback(self, lf: LoadFeedback, t: float) -> None:
        self.stats.load_feedback += 1
        state = self.machine.state
        self._took(*self.feedback.take_load_feedback(lf, t, state is AxisState.ENABLED or state is AxisState.ENABLING))

    def _took(self, taken: bool, jump: str | None) -> bool:
        """What the tracker said of a frame: a duplicated node or an encoder jump faults."""
        if not taken:
            if self.feedback.duplicate_node:
                self._two_sources()
            return False
        if jump is not None:
            self.fault(jump)
        return True

    def _two_sources(self) -> None:
        reason = (f"duplicate node {self.node}: two senders of its feedback (interleaved alive counters); "
                  "its values are no longer taken")
        if self.state == AxisState.FAULT and reason not in self.stats.fault_reasons:
            self.stats.fault_reasons.append(reason)  # said even when another fault came first
        self.fault(reason)

    def on_emergency(self, em: Emergency, t: float) -> None:
        self.stats.emergencies += 1
        reason = watchdogs.emergency(em.error_code)
        if reason is not None and self.active:
            self.fault(reason)

    def new_cycle(self, sync_t: float | None = None) -> None:
        """A new cycle, whose SYNC goes out at sync_t."""
        self.feedback.new_cycle(sync_t)
        self.commanded = False

    def check(self, t: float) -> None:
        """The time watchdogs; call once per cycle."""
        if not self.active:
            return
        wd, since = self.cfg.watchdog, self._since
        if since is None:
            raise RuntimeError(f"axis {self.name}: active with no time it started enabling")
        reason = watchdogs.feedback_silence(t, self.last_feedback_t, since, wd.feedback_timeout)
        if reason is None and self.state == AxisState.ENABLING:
            reason = watchdogs.enable_overdue(t, since, wd.enable_timeout)
        if reason is not None:
            self.fault(reason)

    def check_sample_age(self, age: float) -> None:
        """This cycle runs `age` s after the SYNC the drives sampled at (SYNC from the kernel)."""
        if self.active:
            reason = watchdogs.stale_samples(age, self.cfg.watchdog.feedback_timeout)
            if reason is not None:
                self.fault(reason)

    # ------------------------------------------------------------ output
    def _control_dt(self, cycle_t: float, nominal_dt: float) -> float:
        # a late cycle must not widen the slew limit or the integrators' step: two cycles at most
        return nominal_dt if self._last_control_cycle is None else min(max(cycle_t - self._last_control_cycle, 0.0),
                                                                        2.0 * nominal_dt)

    def prepare(self, reference: Reference, cycle_t: float, nominal_dt: float) -> None:
        """This cycle's reference, known once its SYNC is out: an enabled axis' controller does now
        what needs no feedback, where it can (a `prepare` method: it keeps the work for a step()
        given this very reference object and the same dt)."""
        if self._prepare is None or self.state is not AxisState.ENABLED or self.approach:
            return
        try:
            self._prepare(reference, self._control_dt(cycle_t, nominal_dt))
        except (ValueError, ArithmeticError) as exc:  # as in control(): this axis faults, not the gateway
            self.fault(f"controller failed: {exc}")

    def control(self, reference: Reference, cycle_t: float, nominal_dt: float) -> TorqueCommand:
        """The command for this cycle (call after this cycle's feedback, or when it is missing)."""
        # every cycle of every axis: the state and the feedback are read off the machine and the
        # tracker directly, not through the properties above
        machine, feedback = self.machine, self.feedback
        dt = self._control_dt(cycle_t, nominal_dt)
        last = self._last_control_cycle
        if last is not None and cycle_t - last > 2.0 * nominal_dt and machine.state is AxisState.ENABLED:
            # a loop held up as long as the feedback timeout is as blind as silent feedback (the
            # drives' own answers, where they send without SYNC, do not show it); the usual cycle
            # is tested first, on the hot path
            reason = watchdogs.control_gap(cycle_t - last, self.cfg.watchdog.feedback_timeout)
            if reason is not None:
                self.fault(reason)
        self._last_control_cycle = cycle_t
        self.reference = reference
        self.commanded = True
        if machine.state is AxisState.ENABLING and feedback.drive_state == DriveState.ENABLED:
            self._engage(reference)
        if self.approach:
            reference = self._approached(reference, dt)
            self.reference = reference
        enable = fault_reset = False
        torque = 0.0
        if machine.state is AxisState.ENABLED:
            self._check_enabled(reference, dt)
        state = machine.state
        if state is AxisState.ENABLED:
            fb = AxisFeedback(feedback.motor_position, feedback.motor_velocity, feedback.load_position, self.torque,
                              feedback.complete)
            try:
                torque = self.limiter.apply(self.controller.step(reference, fb, dt), dt)
                enable = True
            except (ValueError, ArithmeticError) as exc:
                self.fault(f"controller failed: {exc}")
                torque = 0.0
            self._score(reference)
        elif state is AxisState.ENABLING:
            enable = True
        elif self._reset_pending and machine.fire(AxisEvent.RESET):
            fault_reset, self._reset_pending = True, False
        self.torque = torque
        stats = self.stats
        if torque > stats.peak_torque or -torque > stats.peak_torque:
            stats.peak_torque = abs(torque)
        stats.commands += 1
        return TorqueCommand(self.node, torque, enable, fault_reset, self.next_alive())

    def next_alive(self) -> int:
        """The alive counter for the next COMMAND (advanced by this call)."""
        alive = self._alive
        self._alive = (alive + 1) % 256
        return alive

    def _engage(self, reference: Reference) -> None:
        """The drive answered Enabled: start the controller from zero with a bumpless approach."""
        self.machine.fire(AxisEvent.DRIVE_ENABLED)
        self.controller.reset(0.0)
        self.limiter.reset(0.0)
        self.approach = (self.motor_velocity - reference.velocity if self.speed_loop
                         else self.motor_position - reference.position)
        self._mark_twist()

    def _check_enabled(self, reference: Reference, dt: float) -> None:
        """The watchdogs of an enabled cycle: following error, then the encoders' agreement."""
        wd, fb = self.cfg.watchdog, self.feedback
        error = (reference.velocity - fb.motor_velocity if self.speed_loop
                 else reference.position - fb.motor_position)
        following = watchdogs.following_error(self.speed_loop, error, wd.max_position_error, wd.max_speed_error)
        # the cross-check runs every enabled cycle, also one that faults: its lag state stays continuous
        disagreement = self.cross_check.update(self.torque, fb.motor_acceleration, fb.motor_position,
                                               fb.load_position if self.has_load_encoder else None, dt)
        reason = following or disagreement
        if reason is not None:
            self.fault(reason)

    def _approached(self, ref: Reference, dt: float) -> Reference:
        """Bumpless engagement: the reference shifted by the remaining approach offset, which
        closes at the configured speed (position loops) or acceleration (speed loops)."""
        lim = self.cfg.limits
        rate = lim.approach_acceleration if self.speed_loop else lim.approach_speed
        step = rate * dt
        off = self.approach
        self.approach = 0.0 if abs(off) <= step else off - math.copysign(step, off)
        closing = -math.copysign(rate, off) if self.approach else 0.0
        if self.speed_loop:
            return Reference(ref.position, ref.velocity + self.approach, ref.acceleration + closing)
        return Reference(ref.position + self.approach, ref.velocity + closing, ref.acceleration)

    def _mark_twist(self) -> None:
        self.cross_check.mark(self.torque, self.motor_position,
                              self.load_position if self.has_load_encoder else None)

    def _score(self, ref: Reference) -> None:
        fb = self.feedback
        if self.speed_loop:
            e = ref.velocity - fb.motor_velocity
        else:
            measured = fb.load_position
            e = ref.position - (measured if measured is not None else fb.motor_position)
        self.error = e
        s = self.stats
        s.error_sq_sum += e * e
        s.error_samples += 1
        if e > s.error_peak or -e > s.error_peak:
            s.error_peak = abs(e)
