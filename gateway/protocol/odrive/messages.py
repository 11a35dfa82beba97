"""The ODrive CANSimple protocol (firmware 0.6.x), as lashgate uses it.

    can_id = node << 5 | cmd, node 0..63, little-endian, floats IEEE 754 single

    0x00 Get_Version            the drive's answer to a remote request: protocol, hardware, firmware
    0x01 Heartbeat              axis error (0.6: the active ODrive errors), axis state, procedure result
    0x02 Estop                  no data
    0x07 Set_Axis_State         requested state (1 idle, 8 closed loop control)
    0x09 Get_Encoder_Estimates  position (turns) and velocity (turns/s) of the motor, at the drive's rate
    0x0B Set_Controller_Mode    control mode (1 torque), input mode (1 passthrough)
    0x0E Set_Input_Torque       N·m at the motor
    0x18 Clear_Errors           identify (0)

Positions, speeds and torques are at the motor; the codec refers them to the gearbox output
with the axis' gear ratio. There is no SYNC: estimates come at the drive's own rate.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Union

from gateway.protocol.model import FLAG, Conversion, Protocol, enum, signal, wire_message

TURNS = Conversion("motor turns to output rad", "{v} * TURN_RAD", "{x} / TURN_RAD",
                   lambda s: {"TURN_RAD": 2.0 * math.pi / s.gear_ratio})
TORQUE_AT_MOTOR = Conversion("output N·m to motor N·m", "{v} * GEAR", "{x} / GEAR", lambda s: {"GEAR": s.gear_ratio})


class AxisState(IntEnum):
    UNDEFINED = 0
    IDLE = 1
    STARTUP_SEQUENCE = 2
    FULL_CALIBRATION_SEQUENCE = 3
    MOTOR_CALIBRATION = 4
    ENCODER_INDEX_SEARCH = 6
    ENCODER_OFFSET_CALIBRATION = 7
    CLOSED_LOOP_CONTROL = 8
    LOCKIN_SPIN = 9
    ENCODER_DIR_FIND = 10
    HOMING = 11
    ENCODER_HALL_POLARITY_CALIBRATION = 12
    ENCODER_HALL_PHASE_CALIBRATION = 13
    ANTICOGGING_CALIBRATION = 14


class ControlMode(IntEnum):
    VOLTAGE_CONTROL = 0
    TORQUE_CONTROL = 1
    VELOCITY_CONTROL = 2
    POSITION_CONTROL = 3


class InputMode(IntEnum):
    INACTIVE = 0
    PASSTHROUGH = 1
    VEL_RAMP = 2
    POS_FILTER = 3
    MIX_CHANNELS = 4
    TRAP_TRAJ = 5
    TORQUE_RAMP = 6
    MIRROR = 7
    TUNING = 8


# ODrive 0.6 error flags the emulated drive sets and the gateway names
ERRORS = {0x00000001: "initializing", 0x00000008: "missing estimate", 0x00000020: "gate driver fault", 0x00000040: "missing input",
          0x00000100: "DC bus over-voltage", 0x00000200: "DC bus under-voltage", 0x00001000: "current limit violation",
          0x00002000: "motor over-temperature", 0x01000000: "watchdog timer expired", 0x02000000: "e-stop requested",
          0x04000000: "spinout detected"}
WATCHDOG_TIMER_EXPIRED, ESTOP_REQUESTED, CURRENT_LIMIT_VIOLATION = 0x01000000, 0x02000000, 0x00001000


def error_words(flags: int) -> str:
    named = [w for bit, w in ERRORS.items() if flags & bit]
    rest = flags & ~sum(ERRORS)
    return ", ".join(named + ([f"0x{rest:08X}"] if rest else [])) or "none"


@wire_message("GET_VERSION_REQUEST", 0x00, 8, sender="GATEWAY", remote=True,
              comment="Remote request for Get_Version.")
class VersionRequest:
    node: int


@wire_message("GET_VERSION", 0x00, 8, sender="DRIVE", comment="Protocol, hardware and firmware versions.")
class Version:
    node: int
    protocol: int = signal("Protocol_Version", 0, 8, comment="CANSimple protocol version (2 for 0.6.x).")
    hw_major: int = signal("Hw_Version_Major", 8, 8, comment="hardware major")
    hw_minor: int = signal("Hw_Version_Minor", 16, 8, comment="hardware minor")
    hw_variant: int = signal("Hw_Version_Variant", 24, 8, comment="hardware variant")
    fw_major: int = signal("Fw_Version_Major", 32, 8, comment="firmware major")
    fw_minor: int = signal("Fw_Version_Minor", 40, 8, comment="firmware minor")
    fw_revision: int = signal("Fw_Version_Revision", 48, 8, comment="firmware revision")
    fw_unreleased: int = signal("Fw_Version_Unreleased", 56, 8, comment="1: an unreleased build")


@wire_message("HEARTBEAT", 0x01, 8, sender="DRIVE", comment="Axis error and state, at the drive's heartbeat rate.")
class OdriveHeartbeat:
    node: int
    axis_error: int = signal("Axis_Error", 0, 32, comment="ODrive 0.6 active error flags.")
    axis_state: AxisState = signal("Axis_State", 32, 8, comment="The axis' state.", conversion=enum(AxisState))
    procedure_result: int = signal("Procedure_Result", 40, 8, comment="Of the last procedure.")
    trajectory_done: bool = signal("Trajectory_Done_Flag", 48, 1, conversion=FLAG, comment="Trajectory done.")


@wire_message("ESTOP", 0x02, 0, sender="GATEWAY", comment="Emergency stop: the axis disarms with ESTOP_REQUESTED.")
class Estop:
    node: int


@wire_message("SET_AXIS_STATE", 0x07, 8, sender="GATEWAY", comment="Request an axis state.")
class SetAxisState:
    node: int
    state: AxisState = signal("Axis_Requested_State", 0, 32, comment="1 idle, 8 closed loop control.",
                              conversion=enum(AxisState))


@wire_message("GET_ENCODER_ESTIMATES", 0x09, 8, sender="DRIVE",
              comment="Position and velocity estimates of the motor, at the drive's cyclic rate.")
class EncoderEstimates:
    node: int
    position: float = signal("Pos_Estimate", 0, 32, unit="rev", is_float=True, conversion=TURNS,
                             comment="Motor position, turns (rad at the output here).")
    velocity: float = signal("Vel_Estimate", 32, 32, unit="rev/s", is_float=True, conversion=TURNS,
                             comment="Motor velocity, turns/s (rad/s at the output here).")


@wire_message("SET_CONTROLLER_MODE", 0x0B, 8, sender="GATEWAY", comment="Control and input modes.")
class SetControllerMode:
    node: int
    control_mode: ControlMode = signal("Control_Mode", 0, 32, comment="1: torque control.",
                                       conversion=enum(ControlMode))
    input_mode: InputMode = signal("Input_Mode", 32, 32, comment="1: passthrough.", conversion=enum(InputMode))


@wire_message("SET_INPUT_TORQUE", 0x0E, 8, sender="GATEWAY", comment="Torque setpoint, N·m at the motor.")
class SetInputTorque:
    node: int
    torque: float = signal("Input_Torque", 0, 32, unit="Nm", is_float=True, conversion=TORQUE_AT_MOTOR,
                           comment="N·m at the motor (at the output here).")


@wire_message("GET_TORQUES", 0x1C, 8, sender="DRIVE",
              comment="The torque the drive's controller targets and its estimate, at the drive's cyclic rate.")
class Torques:
    node: int
    target: float = signal("Torque_Target", 0, 32, unit="Nm", is_float=True, conversion=TORQUE_AT_MOTOR,
                           comment="Torque setpoint the controller follows, N·m at the motor (at the output here).")
    estimate: float = signal("Torque_Estimate", 32, 32, unit="Nm", is_float=True, conversion=TORQUE_AT_MOTOR,
                             comment="Torque estimate from the motor current, N·m at the motor (at the output here).")


@wire_message("CLEAR_ERRORS", 0x18, 1, sender="GATEWAY", comment="Clear the active errors.")
class ClearErrors:
    node: int
    identify: int = signal("Identify", 0, 8, comment="0: do not blink.")


OdriveMessage = Union[VersionRequest, Version, OdriveHeartbeat, Estop, SetAxisState, EncoderEstimates,
                      SetControllerMode, SetInputTorque, Torques, ClearErrors]

ODRIVE = Protocol(
    "odrive",
    tuple(c.WIRE for c in (VersionRequest, Version, OdriveHeartbeat, Estop, SetAxisState, EncoderEstimates,
                           SetControllerMode, SetInputTorque, Torques, ClearErrors)),
    nodes=range(0, 64),
    frame_id=lambda ident, node: node << 5 | ident,
    comment="ODrive CANSimple (firmware 0.6.x) as lashgate uses it.",
)
SUPPORTED_FIRMWARE = (0, 6)  # major, minor
