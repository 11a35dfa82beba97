"""The CiA 402 profile's cyclic frames, as lashgate maps them (CANopen, CiA 301/402).

lashgate writes this mapping into each drive when it commissions it (the PDO mapping objects
0x1600/0x1A00/0x1A01); the cyclic path is then fixed and compiled like the native protocol:

    SYNC        0x080      the SYNC counter (0x1019 = 240: counts 1..240)
    RPDO1       0x200+n    controlword 0x6040 (u16), target torque 0x6071 (i16, per mille of 0x6076)
    TPDO1       0x180+n    statusword 0x6041 (u16), position actual value 0x6064 (i32, counts)
    TPDO2       0x280+n    velocity actual value 0x606C (i32, counts/s), second position 0x60E4.1 (i32)
    EMCY        0x080+n    error code, error register, 5 bytes the drive's own
    heartbeat   0x700+n    NMT state (the gateway's, node 127, is watched by each drive's 0x1016)
    NMT         0x000      command specifier, node (0: all)

Positions and speeds are at the motor, in encoder counts, and the torque in per mille of the
motor's rated torque; the codec refers them to the gearbox output with each axis' gear ratio,
as for the native protocol. SDO (0x600+n, 0x580+n) is off the cyclic path (commissioning); its payload travels whole.
"""

from __future__ import annotations

from enum import IntEnum
from typing import Union

from gateway.protocol.model import (
    LOAD_ANGLE_IF_ANY, MOTOR_ANGLE, TORQUE_PERMILLE, Conversion, Protocol, enum, signal, wire_message,
)
from gateway.protocol.native import Emergency, Heartbeat, NmtState

GATEWAY_NODE = 0x7F
SYNC_OVERFLOW = 240  # 0x1019: the SYNC counter runs 1..240

COUNT_SPEED = Conversion(
    "motor encoder counts/s to output rad/s", "{v} * MOTOR_RAD", "round({x} / MOTOR_RAD)",
    lambda s: {"MOTOR_RAD": s.motor_rad_per_count})


class NmtCommand(IntEnum):
    START = 0x01
    STOP = 0x02
    ENTER_PRE_OPERATIONAL = 0x80
    RESET_NODE = 0x81
    RESET_COMMUNICATION = 0x82


@wire_message("SYNC", 0x080, 1, sender="GATEWAY", comment="SYNC with its counter (0x1019 = 240).")
class CanopenSync:
    counter: int = signal("SyncCounter", 0, 8, comment="1..240, then 1 again.")


@wire_message("NMT", 0x000, 2, sender="GATEWAY", comment="NMT node control.")
class NmtControl:
    command: NmtCommand = signal("Command", 0, 8, comment="NMT command specifier.", conversion=enum(NmtCommand),
                                 choices=tuple((int(c), c.name.title().replace("_", "")) for c in NmtCommand))
    target: int = signal("Node", 8, 8, comment="node addressed, 0: every node.")


@wire_message("GATEWAY_HEARTBEAT", 0x700 + GATEWAY_NODE, 1, sender="GATEWAY",
              comment="Heartbeat of the gateway (node 127), watched by each drive's heartbeat consumer 0x1016.")
class MasterHeartbeat:
    state: NmtState = signal("NmtState", 0, 8, comment="NMT state.", conversion=enum(NmtState),
                             choices=((0, "BootUp"), (4, "Stopped"), (5, "Operational"), (127, "PreOperational")))


@wire_message("RPDO1", 0x200, 4, sender="GATEWAY", comment="Controlword and target torque (CST), on SYNC.")
class Cia402Command:
    node: int
    controlword: int = signal("Controlword", 0, 16, comment="0x6040.")
    torque: float = signal(  # N·m at the gearbox output
        "TargetTorque", 16, 16, signed=True, unit="permille", conversion=TORQUE_PERMILLE,
        comment="0x6071, per mille of the motor rated torque 0x6076.")


@wire_message("TPDO1", 0x180, 6, sender="DRIVE", comment="Statusword and position, answering SYNC.")
class Cia402Status:
    node: int
    statusword: int = signal("Statusword", 0, 16, comment="0x6041.")
    position: float = signal(  # rad at the gearbox output (wraps)
        "PositionActual", 16, 32, signed=True, unit="counts", conversion=MOTOR_ANGLE, comment="0x6064, motor encoder.")


@wire_message("TPDO2", 0x280, 8, sender="DRIVE", comment="Velocity and the load encoder, answering SYNC.")
class Cia402Motion:
    node: int
    velocity: float = signal(  # rad/s at the gearbox output
        "VelocityActual", 0, 32, signed=True, unit="counts/s", conversion=COUNT_SPEED, comment="0x606C.")
    load_position: float = signal(  # rad at the gearbox output (wraps)
        "LoadPosition", 32, 32, signed=True, unit="counts", conversion=LOAD_ANGLE_IF_ANY,
        comment="0x60E4.1, the load encoder; ignored without one (then lashgate maps position actual "
                "0x6064 there, and the emulated drive sends 0).")


@wire_message("SDO_REQUEST", 0x600, 8, sender="GATEWAY", comment="SDO client to server (commissioning).")
class SdoRequest:
    node: int
    payload: int = signal("Payload", 0, 64, comment="The SDO frame's 8 bytes, little-endian (CiA 301).")


@wire_message("SDO_RESPONSE", 0x580, 8, sender="DRIVE", comment="SDO server to client (commissioning).")
class SdoResponse:
    node: int
    payload: int = signal("Payload", 0, 64, comment="The SDO frame's 8 bytes, little-endian (CiA 301).")


Cia402Message = Union[CanopenSync, NmtControl, MasterHeartbeat, Cia402Command, Cia402Status, Cia402Motion,
                      Emergency, Heartbeat]

CIA402 = Protocol(
    "cia402",
    tuple(c.WIRE for c in (CanopenSync, NmtControl, MasterHeartbeat, Cia402Status, Cia402Motion, Cia402Command,
                           Emergency, Heartbeat, SdoRequest, SdoResponse)),
    nodes=range(1, GATEWAY_NODE),  # 127 is the gateway's own
    frame_id=lambda ident, node: ident + node,
    comment="lashgate's CiA 402 cyclic synchronous torque mapping. Classic CAN, 11-bit IDs, little-endian.",
)
