"""An emulated ODrive (CANSimple, firmware 0.6.x) on the same mechanics. Sans-I/O.

It answers Get_Version's remote request, takes Set_Axis_State (idle, closed loop control),
Set_Controller_Mode, Set_Input_Torque (followed only in closed loop control, torque control,
passthrough), Clear_Errors and Estop, and sends its heartbeat and its encoder estimates at its
own rates, unsynchronised with the gateway. Any frame addressed to the axis feeds its watchdog
(as ODrive's axis.config.watchdog_timeout is fed); when it expires the axis disarms with
WATCHDOG_TIMER_EXPIRED. It reports the torque its controller follows (Get_Torques) at
drive.torques_rate. The power stage, torque loop, brake and mechanics are the native drive's
(emulator.drive.DriveModel).
"""

from __future__ import annotations

from gateway.protocol import DriveState, ErrorCode
from gateway.protocol.odrive import (
    AxisState, ClearErrors, ControlMode, EncoderEstimates, Estop, InputMode, OdriveHeartbeat, SetAxisState,
    SetControllerMode, SetInputTorque, Torques, Version, VersionRequest,
)
from gateway.protocol.odrive.messages import ESTOP_REQUESTED, WATCHDOG_TIMER_EXPIRED
from emulator.drive import DriveModel

FIRMWARE = (0, 6, 10)


class OdriveDrive:
    def __init__(self, drive: DriveModel, firmware: tuple[int, int, int] = FIRMWARE):
        self.drive = drive
        self.node = drive.node
        self.firmware = firmware
        self.axis_state = AxisState.IDLE
        self.axis_error = 0
        self.control_mode, self.input_mode = ControlMode.POSITION_CONTROL, InputMode.PASSTHROUGH
        rate = drive.cfg.drive.feedback_rate
        self.estimate_period = 1.0 / rate if rate else None  # None: the cycle (one estimate a tick)
        self._next_estimate = 0.0
        self.torques_period = 1.0 / drive.cfg.drive.torques_rate
        self._next_torques = 0.0
        self.torque_target = 0.0  # what its controller follows (N·m at the output)

    def start_closed_loop(self, torque: float) -> None:
        """In closed loop control, torque control, passthrough, following this torque from the start
        (a run that begins in steady state)."""
        self.axis_state = AxisState.CLOSED_LOOP_CONTROL
        self.control_mode, self.input_mode = ControlMode.TORQUE_CONTROL, InputMode.PASSTHROUGH
        self.torque_target = torque

    def on_message(self, msg, t: float) -> list:
        d = self.drive
        d.commanded(t)  # any frame addressed to the axis feeds its watchdog
        if isinstance(msg, VersionRequest):
            return [Version(self.node, 2, 4, 4, 58, *self.firmware, 0)]
        if isinstance(msg, SetAxisState):
            if msg.state == AxisState.CLOSED_LOOP_CONTROL and not self.axis_error:
                d.power_on()
                if d.state == DriveState.ENABLED:
                    self.axis_state = AxisState.CLOSED_LOOP_CONTROL
            elif msg.state == AxisState.IDLE:
                d.power_off()
                self.axis_state = AxisState.IDLE
        elif isinstance(msg, SetControllerMode):
            self.control_mode, self.input_mode = msg.control_mode, msg.input_mode
        elif isinstance(msg, SetInputTorque):
            torque_mode = self.control_mode == ControlMode.TORQUE_CONTROL and self.input_mode == InputMode.PASSTHROUGH
            if self.axis_state == AxisState.CLOSED_LOOP_CONTROL and not d.commands_ignored:
                self.torque_target = msg.torque if torque_mode else 0.0
                d.command_torque(t, self.torque_target)  # CANSimple has no EMCY: the heartbeat says
        elif isinstance(msg, ClearErrors):
            d.reset_fault()
            self.axis_error = 0
        elif isinstance(msg, Estop):
            self._disarm(ESTOP_REQUESTED)
        return []

    def follow_drive(self) -> None:
        """The power stage's own changes: a watchdog's or an injected fault disarms the axis."""
        if self.drive.state == DriveState.FAULT and not self.axis_error:
            self._disarm(WATCHDOG_TIMER_EXPIRED if self.drive.watchdog_tripped else 0x00000020)  # DRV_FAULT

    def _disarm(self, error: int) -> None:
        self.axis_error |= error
        self.axis_state = AxisState.IDLE
        if self.drive.state != DriveState.FAULT:
            self.drive.inject_fault(ErrorCode.DEVICE_HARDWARE)  # its EMCY is not sent: CANSimple has none

    def on_tick(self, t: float) -> list:
        """Its encoder estimates and its torques, each at its own rate (estimates: or one a tick)."""
        self.follow_drive()
        out: list = []
        if t >= self._next_torques - 1e-9:
            self._next_torques = max(self._next_torques + self.torques_period, t)
            closed = self.axis_state == AxisState.CLOSED_LOOP_CONTROL
            out.append(Torques(self.node, self.torque_target if closed else 0.0, self.drive.motor_torque))
        if self.estimate_period is not None and t < self._next_estimate - 1e-9:
            return out
        if self.estimate_period is not None:
            self._next_estimate = max(self._next_estimate + self.estimate_period, t)
        motor = self.drive.feedback(t)[0]
        return out + [EncoderEstimates(self.node, motor.position, motor.velocity)]

    def heartbeat(self) -> OdriveHeartbeat:
        return OdriveHeartbeat(self.node, self.axis_error, self.axis_state, 0, True)
