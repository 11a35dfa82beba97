"""One emulated drive: power-stage state machine, command watchdog, torque loop, plant, encoders.

Sans-I/O: it is given commands and times and returns what the drive would report. The states
mirror the FEEDBACK frame's DriveState: DISABLED (power stage off, zero torque), ENABLED
(following the torque reference), FAULT (latched, zero torque, cleared only by FaultReset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gateway.config import AxisConfig
from gateway.protocol import (
    DriveFeedback, DriveState, Emergency, ErrorCode, LoadFeedback, TorqueCommand,
)
from gateway.protocol.alive import AliveCounter
from gateway.protocol.model import MOTOR_SPEED
from gateway.protocol.profiles import profile
from emulator.actuator import TorqueActuator
from emulator.encoder import Encoder
from emulator.physics import advance as advance_physics
from emulator.plant import TwoMassPlant


@dataclass
class DriveCounters:
    commands: int = 0
    feedback_sent: int = 0
    watchdog_trips: int = 0
    command_alive: AliveCounter = field(default_factory=AliveCounter)  # COMMAND's counter

    @property
    def command_alive_gaps(self) -> int:
        """Commands missing or out of order, by their alive counter."""
        return self.command_alive.gaps + self.command_alive.stale


class DriveModel:
    def __init__(self, name: str, cfg: AxisConfig):
        self.name, self.cfg, self.node = name, cfg, cfg.node
        d = cfg.drive
        self.plant = TwoMassPlant(cfg.plant, cfg.load)
        self.actuator = TorqueActuator(d.delay, d.lag, d.peak_torque)
        rad_per_count = 2.0 * math.pi / (cfg.encoder.motor_counts_per_rev * d.gear_ratio)
        self.motor_encoder = Encoder(rad_per_count, d.velocity_filter)
        self.load_encoder = (Encoder(2.0 * math.pi / cfg.encoder.load_counts_per_rev)
                             if cfg.encoder.has_load_encoder else None)
        speed = profile(d.profile).protocol.bounds_of(MOTOR_SPEED)  # what the wire carries (None: no limit)
        self.velocity_limit = speed[1] / d.gear_ratio if speed else math.inf
        self.state = DriveState.DISABLED
        self.fault_code = ErrorCode.NO_ERROR
        self.watchdog_tripped = False
        self.last_command_t: float | None = None
        self.safe_torque_off = False  # STO input active: the power stage cannot be enabled
        self._alive = 0  # FEEDBACK and LOAD_FEEDBACK go out together and share it
        self.alive_frozen = False  # a fault injection: the counter stops advancing (a hung firmware task)
        self.commands_ignored = False  # a fault injection: frames still arrive (and feed the watchdog), the
        # torque setpoint no longer changes (a mode changed behind the gateway's back)
        self.motor_torque = 0.0  # Tm at the plant's time (the lag's value at the end of the last step)
        self.counters = DriveCounters()
        self.brake_on = False  # the holding brake is applied
        self.brake_engages_at: float | None = 0.0  # when it will hold (None: released); at rest from the start
        self._h: float | None = None  # the sub-step the lag's decay was computed for
        self._decay = 0.0

    # --------------------------------------------------------------- control
    def start_enabled(self, torque: float, t: float) -> None:
        """Begin a run already enabled, holding this torque (a run that starts in steady state)."""
        self.state = DriveState.ENABLED
        self._power_on()
        self.actuator.hold(torque)
        self.motor_torque = self.actuator.torque
        self.last_command_t = t

    def only_queues(self, cmd: TorqueCommand) -> bool:
        """This command only queues a torque reference, to act at its own time (the drive stays
        enabled): the physics need not be brought up to the command's arrival first."""
        return (self.state == DriveState.ENABLED and cmd.enable and not self.safe_torque_off
                and math.isfinite(cmd.torque))

    def on_command(self, cmd: TorqueCommand, t: float) -> list[Emergency]:
        """Apply a native command frame. Returns the EMCY messages it causes."""
        self.counters.command_alive.take(cmd.alive)
        self.commanded(t)
        if self.state == DriveState.FAULT:
            return self.reset_fault() if cmd.fault_reset else []
        if cmd.enable:
            out = self.power_on()
            return out or self.command_torque(t, cmd.torque)
        self.power_off()
        return []

    # the drive's power stage, whatever protocol asks for it
    def commanded(self, t: float) -> None:
        """A command frame arrived: it feeds the command watchdog."""
        self.counters.commands += 1
        self.last_command_t = t

    def reset_fault(self) -> list[Emergency]:
        """Clear a latched fault (the drive returns to Disabled); an EMCY with code 0 says so."""
        if self.state != DriveState.FAULT:
            return []
        self.state = DriveState.DISABLED
        self.fault_code = ErrorCode.NO_ERROR
        self.watchdog_tripped = False
        return [Emergency(self.node, ErrorCode.NO_ERROR, 0)]

    def power_on(self) -> list[Emergency]:
        """Enable the power stage (not while STO is active or in fault)."""
        if self.state == DriveState.FAULT:
            return []
        if self.safe_torque_off:
            self.state = DriveState.DISABLED
            self.actuator.cut()
            self._power_off()
            return []
        self.state = DriveState.ENABLED
        self._power_on()
        return []

    def power_off(self) -> None:
        if self.state == DriveState.ENABLED:
            self.state = DriveState.DISABLED
            self.actuator.cut()
            self._power_off()

    def command_torque(self, t: float, torque: float) -> list[Emergency]:
        """A torque reference for the enabled power stage (N·m at the output)."""
        if self.state != DriveState.ENABLED or self.commands_ignored:
            return []
        if not math.isfinite(torque):
            return self._fault(ErrorCode.INTERNAL_SOFTWARE)
        self.actuator.command(t, torque)
        return []

    def watchdog_expired(self, t: float) -> bool:
        """The command watchdog trips at time t (check_watchdog faults the drive)."""
        return (self.state == DriveState.ENABLED and self.last_command_t is not None
                and t - self.last_command_t > self.cfg.drive.command_timeout + 1e-9)

    def check_watchdog(self, t: float) -> list[Emergency]:
        if self.watchdog_expired(t):
            self.watchdog_tripped = True
            self.counters.watchdog_trips += 1
            return self._fault(ErrorCode.COMMAND_TIMEOUT)
        return []

    def inject_fault(self, code: ErrorCode) -> list[Emergency]:
        """Latch a drive fault (e.g. an encoder or over-current fault) as the hardware would."""
        return self._fault(code)

    def _fault(self, code: ErrorCode) -> list[Emergency]:
        self.state = DriveState.FAULT
        self.fault_code = code
        self.actuator.cut()
        self._power_off()
        return [Emergency(self.node, int(code), 0x01)]

    # --------------------------------------------------------------- physics
    def advance(self, first_step: int, n_steps: int, h: float) -> None:
        """The physics over n_steps sub-steps of h on the core's grid, the first ending at
        (first_step + 1)·h. The brake engages at its time, within the steps if it falls there."""
        engage = self.brake_engages_at
        if engage is not None and not self.brake_on:
            ahead = int(math.ceil(engage / h - 1e-9)) - first_step  # steps before it holds
            if ahead >= n_steps:
                return self._advance(first_step, n_steps, h, False)
            if ahead > 0:
                self._advance(first_step, ahead, h, False)
                first_step, n_steps = first_step + ahead, n_steps - ahead
            self.brake_on = True
        self._advance(first_step, n_steps, h, self.brake_on)

    def _advance(self, first_step: int, n_steps: int, h: float, brake_on: bool) -> None:
        p, a = self.plant, self.actuator
        enabled = self.state == DriveState.ENABLED
        if h != self._h:
            self._h, self._decay = h, a.decay(h)
        taken, contacts = advance_physics(p.x, p.p, p.steps, p.sines, a.x, a.p, a.queue, a.waiting if enabled else 0,
                                          enabled, brake_on, first_step, n_steps, h, self._decay,
                                          p.contact_buffer(n_steps))
        if taken:
            a.taken(taken)
        if contacts:
            p.note_contacts(contacts)
        self.motor_torque = a.torque if enabled else 0.0

    # ----------------------------------------------------------------- brake
    def _power_on(self) -> None:
        """The power stage is on: the brake releases."""
        self.brake_on, self.brake_engages_at = False, None

    def _power_off(self) -> None:
        """The power stage went off (Disable, a fault, STO): the brake holds after its delay."""
        if self.brake_engages_at is None:
            self.brake_engages_at = self.plant.t + self.cfg.plant.brake.engage_delay

    # -------------------------------------------------------------- feedback
    def feedback(self, t: float) -> list:
        """The encoders read at time t. The physics stands on its grid at or before t, up to a step
        back: the angles are carried to t at their speeds (exact to second order in the step)."""
        p = self.plant
        ahead = min(max(t - p.t, 0.0), self._h or 0.0)
        pos, vel = self.motor_encoder.sample(p.theta_m + ahead * p.omega_m, t)
        vel = max(-self.velocity_limit, min(self.velocity_limit, vel))
        out: list = [DriveFeedback(self.node, pos, vel, self.state, self.actuator.saturated,
                                   self.watchdog_tripped, self._alive)]
        if self.load_encoder is not None:
            out.append(LoadFeedback(self.node, self.load_encoder.quantise(p.theta_l + ahead * p.omega_l),
                                   self._alive))
        if not self.alive_frozen:
            self._alive = (self._alive + 1) % 256
        self.counters.feedback_sent += 1
        return out

    def settle(self, position: float, speed: float, t: float) -> float:
        """Put the mechanics in steady state; return the holding motor torque."""
        torque = self.plant.settle(position, speed, t)
        self.motor_encoder.preset(self.plant.theta_m, speed, t)
        return torque
