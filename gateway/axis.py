"""One axis of the gateway: its state machine, watchdogs, controller and limits. Sans-I/O.

States: DISABLED (commands with Enable=0) → ENABLING (Enable=1, zero torque, until the drive
reports Enabled) → ENABLED (controller output through the limiter) → FAULT (Enable=0, zero
torque, latched until an explicit reset). Every path to FAULT ends in zero torque:
feedback silence longer than watchdog.feedback_timeout, a drive that reports Fault or sends an
EMCY, a drive that leaves Enabled on its own, a drive that does not enable in time, a following
error beyond watchdog.max_position_error (position loops) or watchdog.max_speed_error (speed
loops), an encoder that jumps (a position step its reported speed does not explain), motor and load
encoders that disagree (one stuck or slipping), and a controller output that is not a finite number.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

from gateway.config import AxisConfig
from gateway.config.schema import AxisModelConfig
from gateway.control.registry import is_speed_loop
from gateway.control import AxisFeedback, Controller, Reference, TorqueLimiter
from gateway.protocol.alive import AliveCounter
from gateway.protocol import DriveFeedback, DriveState, Emergency, ErrorCode, LoadFeedback, TorqueCommand


class AxisState(str, Enum):
    DISABLED = "disabled"
    ENABLING = "enabling"
    ENABLED = "enabled"
    FAULT = "fault"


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
                 position_span: float = 0.0, load_position_span: float = 0.0, period: float | None = None):
        self.name, self.cfg, self.node = name, cfg, cfg.node
        self.period = period  # the cycle: feedback is sampled once a cycle, counted by its alive counter
        self.controller = controller
        self.limiter = TorqueLimiter(cfg.limits)
        # the mechanics as the gateway believes them (never the emulator's plant)
        self.model = cfg.model if cfg.model is not None else AxisModelConfig.of_plant(cfg.plant)
        self.speed_loop = is_speed_loop(cfg.controller.type)
        self._unwrap_motor = Unwrapper(position_span)
        self._unwrap_load = Unwrapper(load_position_span)
        self.state = AxisState.DISABLED
        self.fault_reason: str | None = None
        self.drive_state: DriveState | None = None
        self.motor_position = self.motor_velocity = 0.0
        self.load_position: float | None = None
        self._last_load_t: float | None = None
        self._last_load_speed: float | None = None
        self.last_feedback_t: float | None = None
        self.reference = Reference()  # the reference the controller followed last cycle
        self.approach = 0.0  # offset from the commanded reference still to be closed (rad or rad/s)
        self.torque = 0.0
        self.error = 0.0  # tracking error of the controlled variable, last enabled cycle
        self.stats = AxisStats()
        self._since: float | None = None  # when enabling (or a run already enabled) started
        self._reset_pending = False
        self._alive = 0
        self._last_control_cycle: float | None = None
        self._twist0: float | None = None  # motor − load angle when the axis enabled
        self._applied_torque = 0.0  # the drive's torque, as the command through its delay and lag
        self._disagreeing = 0.0  # s the encoders have disagreed for
        self._last_velocity = 0.0
        self.has_load_encoder = cfg.encoder.load_counts_per_rev > 0
        self.fresh = False  # FEEDBACK received since the last SYNC
        self.load_fresh = False  # LOAD_FEEDBACK received since the last SYNC
        self.commanded = False  # COMMAND sent since the last SYNC

    # ------------------------------------------------------------ requests
    def request_enable(self, t: float) -> None:
        if self.state == AxisState.DISABLED:
            self.state, self._since = AxisState.ENABLING, t

    def request_disable(self) -> None:
        if self.state in (AxisState.ENABLING, AxisState.ENABLED):
            self.state = AxisState.DISABLED
            self.torque = 0.0

    def request_reset(self) -> None:
        """Clear this axis' fault, and the drive's (also one left latched from an earlier session)."""
        if self.state == AxisState.FAULT or (self.state == AxisState.DISABLED and self.drive_state == DriveState.FAULT):
            self._reset_pending = True

    def start_enabled(self, torque: float, t: float) -> None:
        """Begin a run already enabled at this torque (a run that starts in steady state)."""
        self.state, self._since, self.drive_state = AxisState.ENABLED, t, DriveState.ENABLED
        self.controller.reset(torque)
        self.limiter.reset(torque)
        self.torque = torque
        self._mark_twist()

    def fault(self, reason: str) -> None:
        if self.state != AxisState.FAULT:
            self.state, self.fault_reason = AxisState.FAULT, reason
            self.stats.fault_reasons.append(reason)
        self.torque = 0.0
        self.limiter.reset(0.0)

    # ------------------------------------------------------------- inputs
    @property
    def active(self) -> bool:
        return self.state in (AxisState.ENABLING, AxisState.ENABLED)

    def on_feedback(self, fb: DriveFeedback, t: float) -> None:
        # the hottest path of the gateway (every FEEDBACK frame): _check_encoder_step's test written out
        s = self.stats
        s.feedback += 1
        counter = s.feedback_alive
        first = counter.last is None
        if not self._fresh(counter, fb.alive):
            return
        state = self.state
        active = state is AxisState.ENABLED or state is AxisState.ENABLING
        position = self._unwrap_motor(fb.position)
        last_t = self.last_feedback_t
        if last_t is not None and active:
            dt = counter.step * self.period if self.period is not None and not first else t - last_t
            unexplained = position - self.motor_position - 0.5 * (fb.velocity + self.motor_velocity) * max(dt, 0.0)
            if abs(unexplained) > self.cfg.watchdog.max_encoder_step:
                self._check_encoder_step("motor", position - self.motor_position,
                                         0.5 * (fb.velocity + self.motor_velocity), dt)
        self.motor_position = position
        self.motor_velocity = fb.velocity
        self.drive_state = fb.state
        self.last_feedback_t = t
        self.fresh = True
        if self.active:
            if fb.state == DriveState.FAULT:
                self.fault("drive reports Fault" + (" (its command watchdog tripped: commands stopped "
                                                    "arriving, e.g. an earlier gateway was killed)"
                                                    if fb.watchdog_tripped else ""))
            elif self.state == AxisState.ENABLED and fb.state != DriveState.ENABLED:
                self.fault(f"drive left Enabled on its own (now {fb.state.name})")

    def on_load_feedback(self, lf: LoadFeedback, t: float) -> None:
        self.stats.load_feedback += 1
        counter = self.stats.load_alive
        first = counter.last is None
        if not self._fresh(counter, lf.alive):
            return
        position = self._unwrap_load(lf.position)
        if self.load_position is not None and self._last_load_t is not None:
            # no speed is reported for the load: its last step, at constant speed, is what it explains
            dt = counter.step * self.period if self.period is not None and not first else t - self._last_load_t
            step = position - self.load_position
            if self._last_load_speed is not None:
                self._check_encoder_step("load", step, self._last_load_speed, dt)
            self._last_load_speed = step / dt if dt > 0.0 else None
        self.load_position = position
        self._last_load_t = t
        self.load_fresh = True

    @property
    def duplicate_node(self) -> bool:
        """Two senders answer for this node: its values are no longer taken."""
        return self.stats.feedback_alive.two_sources or self.stats.load_alive.two_sources

    def _fresh(self, counter: AliveCounter, alive: int) -> bool:
        """The frame is new and its node trusted: stale frames and a duplicated node's are dropped."""
        if not counter.take(alive):
            if counter.two_sources:
                self._two_sources()
            return False
        return not self.duplicate_node

    def _two_sources(self) -> None:
        reason = (f"duplicate node {self.node}: two senders of its feedback (interleaved alive counters); "
                  "its values are no longer taken")
        if self.state == AxisState.FAULT and reason not in self.stats.fault_reasons:
            self.stats.fault_reasons.append(reason)  # said even when another fault came first
        self.fault(reason)

    @property
    def ready(self) -> bool:
        """This cycle's feedback is complete and no command has been sent for it yet."""
        return self.fresh and not self.commanded and (self.load_fresh or not self.has_load_encoder)

    def new_cycle(self) -> None:
        self.fresh = self.load_fresh = self.commanded = False

    def on_emergency(self, em: Emergency, t: float) -> None:
        self.stats.emergencies += 1
        if em.error_code != ErrorCode.NO_ERROR and self.active:
            try:
                name = ErrorCode(em.error_code).name
            except ValueError:
                name = "unknown"
            self.fault(f"drive EMCY 0x{em.error_code:04X} ({name})")

    def check(self, t: float) -> None:
        """Watchdogs; call once per cycle."""
        if not self.active:
            return
        wd = self.cfg.watchdog
        last = self.last_feedback_t if self.last_feedback_t is not None and self.last_feedback_t >= self._since else self._since
        if t - last > wd.feedback_timeout + 1e-9:
            self.fault(f"feedback silent for {t - last:.3f} s (limit {wd.feedback_timeout:g} s)")
        elif self.state == AxisState.ENABLING and t - self._since > wd.enable_timeout + 1e-9:
            self.fault(f"drive did not enable within {wd.enable_timeout:g} s")

    # ------------------------------------------------------------ output
    def control(self, reference: Reference, cycle_t: float, nominal_dt: float) -> TorqueCommand:
        """The command for this cycle (call after this cycle's feedback, or when it is missing)."""
        # a late cycle must not widen the slew limit or the integrators' step: two cycles at most
        dt = nominal_dt if self._last_control_cycle is None else min(max(cycle_t - self._last_control_cycle, 0.0),
                                                                      2.0 * nominal_dt)
        self._last_control_cycle = cycle_t
        self.reference = reference
        self.commanded = True
        if self.state == AxisState.ENABLING and self.drive_state == DriveState.ENABLED:
            self.state = AxisState.ENABLED
            self.controller.reset(0.0)
            self.limiter.reset(0.0)
            self.approach = (self.motor_velocity - reference.velocity if self.speed_loop
                             else self.motor_position - reference.position)
            self._mark_twist()
        if self.approach:
            reference = self._approached(reference, dt)
            self.reference = reference
        enable = fault_reset = False
        torque = 0.0
        if self.state == AxisState.ENABLED:
            self._check_following_error(reference)
            self._check_encoders_agree(dt)
        if self.state == AxisState.ENABLED:
            fb = AxisFeedback(self.motor_position, self.motor_velocity, self.load_position, self.torque)
            try:
                torque = self.limiter.apply(self.controller.step(reference, fb, dt), dt)
                enable = True
            except (ValueError, ArithmeticError) as exc:
                self.fault(f"controller failed: {exc}")
                torque = 0.0
            self._score(reference)
        elif self.state == AxisState.ENABLING:
            enable = True
        elif self._reset_pending and self.state in (AxisState.FAULT, AxisState.DISABLED):
            fault_reset, self._reset_pending = True, False
            self.state, self.fault_reason = AxisState.DISABLED, None
        self.torque = torque
        self.stats.peak_torque = max(self.stats.peak_torque, abs(torque))
        self.stats.commands += 1
        return TorqueCommand(self.node, torque, enable, fault_reset, self.next_alive())

    def next_alive(self) -> int:
        """The alive counter for the next COMMAND (advanced by this call)."""
        alive = self._alive
        self._alive = (alive + 1) % 256
        return alive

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

    def _check_encoder_step(self, which: str, step: float, speed: float, dt: float) -> None:
        """A position step the reported speed cannot explain is an encoder fault, not motion."""
        unexplained = step - speed * max(dt, 0.0)
        if self.active and abs(unexplained) > self.cfg.watchdog.max_encoder_step:
            self.fault(f"{which} encoder jumped {unexplained:+.4f} rad in {dt * 1e3:.1f} ms (beyond "
                       f"watchdog.max_encoder_step {self.cfg.watchdog.max_encoder_step:g} rad)")

    def _mark_twist(self) -> None:
        """Motor minus load angle at enabling: the encoders' relative zero (both are incremental)."""
        self._applied_torque = self.torque
        self._last_velocity = self.motor_velocity
        self._twist0 = (self.motor_position - self.load_position - self.torque / self.model.stiffness
                        if self.has_load_encoder and self.load_position is not None else None)

    def _check_encoders_agree(self, dt: float) -> None:
        """With a load encoder, motor minus load angle (from its value at enabling) is the gap
        position plus the gear's twist, and the twist is the shaft torque over the stiffness: the
        commanded torque through the drive's delay and lag (a first-order lag of their sum) less
        what accelerated the motor. What that does not explain must stay within the play and a
        margin; more, for longer than watchdog.encoder_disagreement_time, is a stuck, slipping or
        jumping encoder on one side."""
        model, drive = self.model, self.cfg.drive
        acceleration = (self.motor_velocity - self._last_velocity) / dt if dt > 0.0 else 0.0
        self._last_velocity = self.motor_velocity
        applied = self._applied_torque
        tau = drive.delay + drive.lag
        self._applied_torque += (self.torque - applied) * (1.0 - math.exp(-dt / tau) if tau > 0.0 else 1.0)
        if self._twist0 is None:
            if self.has_load_encoder and self.load_position is not None:
                self._mark_twist()
            return
        shaft_torque = applied - model.motor_inertia * acceleration
        residual = self.motor_position - self.load_position - self._twist0 - shaft_torque / model.stiffness
        limit = self.encoder_disagreement_limit
        if abs(residual) <= limit:
            self._disagreeing = 0.0
            return
        self._disagreeing += dt  # a crossing's transient passes; a stuck or slipped encoder stays
        if self._disagreeing > self.cfg.watchdog.encoder_disagreement_time + 1e-9:
            self.fault(f"motor and load encoders disagree by {residual:+.4f} rad beyond the twist the torque explains "
                       f"(watchdog.max_encoder_disagreement {limit:g} rad): an encoder is stuck or slipping")

    @property
    def encoder_disagreement_limit(self) -> float:
        wd, model = self.cfg.watchdog, self.model
        if wd.max_encoder_disagreement is not None:
            return wd.max_encoder_disagreement
        return model.backlash + 0.5 * self.cfg.limits.max_torque / model.stiffness

    def _check_following_error(self, ref: Reference) -> None:
        wd = self.cfg.watchdog
        if self.speed_loop:
            e = ref.velocity - self.motor_velocity
            if abs(e) > wd.max_speed_error:
                self.fault(f"speed error {e:+.3f} rad/s beyond {wd.max_speed_error:g} rad/s")
        else:
            e = ref.position - self.motor_position
            if abs(e) > wd.max_position_error:
                self.fault(f"following error {e:+.4f} rad beyond {wd.max_position_error:g} rad")

    def _score(self, ref: Reference) -> None:
        if self.speed_loop:
            e = ref.velocity - self.motor_velocity
        else:
            measured = self.load_position if self.load_position is not None else self.motor_position
            e = ref.position - measured
        self.error = e
        s = self.stats
        s.error_sq_sum += e * e
        s.error_samples += 1
        s.error_peak = max(s.error_peak, abs(e))
