"""The lashgate native drive protocol: its messages, each field declared with its signal.

This is the one description of the protocol: the DBC (dbc/lashgate.dbc, written by
dbc/generate.py), the codec's layouts and the wire limits all come from it. Values are in SI
units, referred to the gearbox output; the per-node scaling (encoder resolution, gear ratio,
rated torque) is applied by the codec.

Layout follows the CANopen predefined connection set (CiA 301) so that candump reads familiar:
SYNC 0x080, EMCY 0x080+n, TPDO1 0x180+n (feedback), RPDO1 0x200+n (command), TPDO2 0x280+n
(load encoder), RPDO2 range 0x300+n (setpoints), heartbeat 0x700+n. Little-endian payloads.

Treat messages as values: nothing changes a message once made. They are not frozen because a
frozen dataclass costs 3.6 µs to build against 0.8 µs, on a path that runs for every frame.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Union

from gateway.protocol.model import (
    FIXED, FLAG, LOAD_ANGLE, MOTOR_ANGLE, MOTOR_SPEED, TORQUE_PERMILLE, Protocol, enum, signal, wire_message,
)

GATEWAY_NODE = 0x7F


class DriveState(IntEnum):
    DISABLED = 0
    ENABLED = 1
    FAULT = 2


class NmtState(IntEnum):
    BOOT_UP = 0
    STOPPED = 4
    OPERATIONAL = 5
    PRE_OPERATIONAL = 127


class GatewayState(IntEnum):
    STARTING = 0
    RUNNING = 1
    FAULT = 2
    STOPPING = 3


class ErrorCode(IntEnum):
    """CiA 301 emergency error codes the drives use."""

    NO_ERROR = 0x0000
    OVER_CURRENT = 0x2310
    DEVICE_HARDWARE = 0x5000
    INTERNAL_SOFTWARE = 0x6100
    ENCODER_FAULT = 0x7305
    COMMAND_TIMEOUT = 0x8130
    FOLLOWING_ERROR = 0x8611


_NMT_CHOICES = ((0, "BootUp"), (4, "Stopped"), (5, "Operational"), (127, "PreOperational"))
_ALIVE = "Increments by one (mod 256) with every frame of this message; a gap means lost frames."


SYNC_COUNTER_SPAN = 256  # the SYNC's counter runs 0..255 (its 8 bits)


@wire_message("SYNC", 0x080, 1, sender="GATEWAY", comment=(
    "SYNC from the gateway, once per control cycle. Every drive samples its encoders and answers "
    "with FEEDBACK (and LOAD_FEEDBACK)."))
class Sync:
    counter: int = signal("SyncCounter", 0, 8, comment="Cycle counter, increments by one (mod 256) every SYNC.")


@wire_message("GATEWAY_HEARTBEAT", 0x700 + GATEWAY_NODE, 6, sender="GATEWAY",
              comment="Heartbeat of the gateway (node 127).")
class GatewayHeartbeat:
    nmt_state: NmtState = signal("NmtState", 0, 8, comment="NMT state.", choices=_NMT_CHOICES,
                                 conversion=enum(NmtState))
    state: GatewayState = signal("GatewayState", 8, 8, comment="Gateway machine state.",
                                 choices=((0, "Starting"), (1, "Running"), (2, "Fault"), (3, "Stopping")),
                                 conversion=enum(GatewayState))
    session: int = signal(
        "SetpointSession", 16, 32,
        comment="The session SETPOINT frames are signed in (input.key_file with input.source = can): a random "
                "number the gateway draws, and draws again after a refused frame while parked; 0 without a key.",
        default=0)


@wire_message("FEEDBACK", 0x180, 8, sender="DRIVE", comment=(
    "Drive feedback (TPDO1), sent by drive n in answer to every SYNC. Position and velocity are "
    "of the motor shaft; the gateway refers them to the gearbox output with the axis' gear ratio."))
class DriveFeedback:
    node: int
    position: float = signal(  # rad at the gearbox output (wraps, see Codec.position_span)
        "MotorPosition", 0, 32, signed=True, unit="counts", conversion=MOTOR_ANGLE,
        comment="Motor shaft encoder position in counts (counts per motor revolution in the axis config). "
                "Wraps modulo 2^32; the gateway unwraps it.")
    velocity: float = signal(  # rad/s, motor speed referred to the gearbox output
        "MotorVelocity", 32, 16, signed=True, factor=0.01, unit="rad/s", conversion=MOTOR_SPEED,
        comment="Motor shaft speed, filtered difference of the encoder position. Range +-327.67 rad/s (3129 rpm).")
    state: DriveState = signal(
        "DriveState", 48, 2, comment="Power stage state.", conversion=enum(DriveState),
        choices=((0, "Disabled"), (1, "Enabled"), (2, "Fault"), (3, "Reserved")))
    torque_saturated: bool = signal(
        "TorqueSaturated", 50, 1, conversion=FLAG,
        comment="1 while the torque reference is clipped at the drive's peak torque.")
    watchdog_tripped: bool = signal(
        "WatchdogTripped", 51, 1, conversion=FLAG,
        comment="1 after the drive zeroed torque because command frames stopped arriving; cleared by FaultReset.")
    alive: int = signal("AliveCounter", 56, 8, comment=_ALIVE)


@wire_message("LOAD_FEEDBACK", 0x280, 5, sender="DRIVE", comment=(
    "Optional load-side encoder (TPDO2), sent by drive n after FEEDBACK when the axis has a load encoder."))
class LoadFeedback:
    node: int
    position: float = signal(  # rad at the gearbox output (wraps, see Codec.load_position_span)
        "LoadPosition", 0, 32, signed=True, unit="counts", conversion=LOAD_ANGLE,
        comment="Load (gearbox output) encoder position in counts (counts per output revolution in the axis config).")
    alive: int = signal("AliveCounter", 32, 8, comment=_ALIVE)


@wire_message("COMMAND", 0x200, 4, sender="GATEWAY", comment=(
    "Torque command (RPDO1) from the gateway to drive n, one per cycle. Every frame feeds the drive's "
    "command watchdog; without one for the configured timeout the drive zeroes torque and faults."))
class TorqueCommand:
    node: int
    torque: float = signal(  # N·m at the gearbox output
        "TargetTorque", 0, 16, signed=True, factor=0.1, unit="permille", conversion=TORQUE_PERMILLE,
        comment="Torque reference in per mille of the axis' rated output torque (CiA 402 0x6071 style), "
                "0.1 permille steps, range +-3276.7 permille (+-3.28 x rated). Positive drives the load positive.")
    enable: bool = signal("Enable", 16, 1, conversion=FLAG,
                          comment="1: power stage on, follow TargetTorque. 0: power stage off, zero torque.")
    fault_reset: bool = signal(
        "FaultReset", 17, 1, conversion=FLAG,
        comment="1: clear a latched drive fault (the drive returns to Disabled). Ignored unless in Fault.")
    alive: int = signal("AliveCounter", 24, 8, comment=_ALIVE)


@wire_message("EMCY", 0x080, 8, sender="DRIVE", comment=(
    "Emergency (CiA 301 EMCY) from drive n, sent once when it enters Fault and once (code 0) on reset."))
class Emergency:
    node: int
    error_code: int = signal(  # an ErrorCode value, or an unknown code passed through
        "ErrorCode", 0, 16, comment="CiA 301 emergency error code.",
        choices=((0x0000, "NoError"), (0x2310, "OverCurrent"), (0x5000, "DeviceHardware"),
                 (0x6100, "InternalSoftware"), (0x7305, "EncoderFault"), (0x8130, "CommandTimeout"),
                 (0x8611, "FollowingError")))
    error_register: int = signal("ErrorRegister", 16, 8,
                                 comment="CiA 301 error register (0x1001); bit 0 generic error.")


@wire_message("HEARTBEAT", 0x700, 1, sender="DRIVE",
              comment="NMT heartbeat (CiA 301) of drive n, sent at the drive's heartbeat period.")
class Heartbeat:
    node: int
    state: NmtState = signal("NmtState", 0, 8, comment="NMT state.", choices=_NMT_CHOICES, conversion=enum(NmtState))


@wire_message("SETPOINT", 0x300, 8, sender="MOTION", comment=(
    "Motion setpoint for axis n (RPDO2 range) from the motion software to the gateway: the CAN "
    "alternative to the UDP input (input.source = can). The gateway soft-limits and rate-limits it."))
class AxisSetpoint:
    """A motion setpoint for the axis on this node, from the motion software over CAN."""

    node: int
    position: float = signal(  # rad, load side, from the axis' zero
        "TargetPosition", 0, 32, signed=True, factor=1e-6, unit="rad", conversion=FIXED,
        comment="Load-side target position of axis n from its zero, 1 microradian steps, range +-2147 rad.")
    counter: int = signal(
        "SetpointCounter", 32, 8,
        comment="Increments by one (mod 256) with every setpoint of this axis; an older or repeated one is dropped.")
    mac: int = signal(
        "SetpointMac", 40, 24,
        comment="With input.key_file: the first 3 bytes of HMAC-SHA256 over the node, the target and the "
                "setpoint's whole count in the gateway's session (gateway.motion.setpoint_mac); 0 without a key.",
        default=0)


Message = Union[Sync, DriveFeedback, LoadFeedback, TorqueCommand, Emergency, Heartbeat, GatewayHeartbeat,
                AxisSetpoint]

NATIVE = Protocol(
    "native",
    tuple(c.WIRE for c in (Sync, GatewayHeartbeat, DriveFeedback, LoadFeedback, TorqueCommand, Emergency,
                           Heartbeat, AxisSetpoint)),
    nodes=range(1, 7),
    frame_id=lambda ident, node: ident + node,
    comment=("lashgate native drive protocol. Classic CAN, 11-bit IDs, little-endian payloads. "
             "Bus budget per cycle (worst-case bit stuffing, linux/can/length.h): SYNC 65 bits, COMMAND 95, "
             "FEEDBACK 135, LOAD_FEEDBACK 105. 3 axes with load encoders at 500 Hz use 54 % of 1 Mbit/s; "
             "without load encoders 38 %. 3 axes at 1 kHz without load encoders use 76 %."),
)
