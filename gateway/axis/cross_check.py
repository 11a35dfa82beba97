"""The motor and load encoders checked against each other through the gear's model. Sans-I/O.

With a load encoder, motor minus load angle (from its value at enabling) is the gap position plus
the gear's twist, and the twist is the shaft torque over the stiffness: the commanded torque
through the drive's delay and lag (a first-order lag of their sum) less what accelerated the
motor. What that does not explain must stay within the play and a margin; more, for longer than
watchdog.encoder_disagreement_time, is a stuck, slipping or jumping encoder on one side. The
mechanics are the gateway's belief (`[axis.NAME.model]`), never the emulator's plant.
"""

from __future__ import annotations

import math

from gateway.axis.watchdogs import encoder_disagreement
from gateway.config.schema import AxisModelConfig, DriveConfig


class EncoderCrossCheck:
    def __init__(self, model: AxisModelConfig, drive: DriveConfig, limit: float, allowed_time: float,
                 extra_delay: float = 0.0):
        self.model, self.drive = model, drive
        self.tau = drive.delay + drive.lag + extra_delay  # the command to the shaft: dead time, lag, the bus's wait
        self.limit = limit  # rad the residual may reach
        self.allowed_time = allowed_time  # s it may exceed that
        self._twist0: float | None = None  # motor − load angle when the axis enabled
        self._applied_torque = 0.0  # the drive's torque, as the command through its delay and lag
        self._disagreeing = 0.0  # s the encoders have disagreed for

    def mark(self, torque: float, motor_position: float, load_position: float | None) -> None:
        """The encoders' relative zero at enabling (both are incremental)."""
        self._applied_torque = torque
        self._twist0 = (motor_position - load_position - torque / self.model.stiffness
                        if load_position is not None else None)

    def update(self, torque: float, motor_acceleration: float, motor_position: float, load_position: float | None,
               dt: float) -> str | None:
        """One enabled cycle (`torque`: last cycle's command; `motor_acceleration`: between the
        motor's last two samples, over the time between them, which a host's hold-up makes longer
        than the cycle); the reason to fault, or None."""
        model = self.model
        applied = self._applied_torque
        tau = self.tau
        self._applied_torque += (torque - applied) * (1.0 - math.exp(-dt / tau) if tau > 0.0 else 1.0)
        twist0 = self._twist0
        if load_position is None:  # no load encoder: nothing to check against
            return None
        if twist0 is None:
            self.mark(torque, motor_position, load_position)
            return None
        shaft_torque = applied - model.motor_inertia * motor_acceleration
        residual = motor_position - load_position - twist0 - shaft_torque / model.stiffness
        if abs(residual) <= self.limit:
            self._disagreeing = 0.0
            return None
        self._disagreeing += dt  # a crossing's transient passes; a stuck or slipped encoder stays
        return encoder_disagreement(residual, self.limit, self._disagreeing, self.allowed_time)
