"""What the gateway was asked to do, written into its own recordings beside the frames.

One REFERENCE and one REFERENCE_ACCELERATION record per axis and cycle (the reference position,
velocity and acceleration the controller followed) and one MACHINE record per cycle (the
supervisor's state, the enabled axes, the cycle). They are ordinary CAN frames with 29-bit
identifiers, which no drive profile uses (every profile's frames are 11-bit), so any python-can
reader and every log format keep them, and the DBC (dbc/lashgate.dbc) describes them beside the
native messages, so `cantools decode` reads a recording whole. They go to the log only, never
on the bus.

    MACHINE                  0x1A5E0000          u8 state (MachineRecordState), u16 enabled nodes
                                                 (bit n-1: node n), u32 cycle
    REFERENCE_n              0x1A5E1000 | n      float32 position (rad), float32 velocity (rad/s)
    REFERENCE_ACCELERATION_n 0x1A5E2000 | n      float32 acceleration (rad/s²)

Floats, not scaled integers: a compensator that differentiates its reference turns a quantum
of velocity into torque noise, and a replay is to give back what the session commanded.
"""

from __future__ import annotations

from enum import IntEnum
from functools import lru_cache
from typing import Union

import can

from gateway.protocol.codec import Codec
from gateway.protocol.model import REAL, DecodeError, EncodeError, NodeScaling, Protocol, enum, signal, wire_message


class MachineRecordState(IntEnum):
    NONE = 0  # a job without a supervisor (the built-in cue, identify)
    STARTING = 1
    PARKING = 2
    PARKED = 3
    RUNNING = 4
    ESTOP = 5
    FAULT = 6
    STOPPING = 7


@wire_message("MACHINE", 0x00, 8, sender="GATEWAY",
              comment="Recording only: the machine's state and enabled axes in this cycle.")
class MachineRecord:
    state: MachineRecordState = signal("MachineState", 0, 8, comment="The supervisor's state (0: none).",
                                       conversion=enum(MachineRecordState))
    enabled: int = signal("EnabledNodes", 16, 16, comment="Bit n-1 set: node n is enabled.")
    cycle: int = signal("Cycle", 32, 32, comment="The gateway's cycle count.")


@wire_message("REFERENCE", 0x10, 8, sender="GATEWAY",
              comment="Recording only: the reference the axis' controller followed in this cycle.")
class ReferenceRecord:
    node: int
    position: float = signal("Position", 0, 32, unit="rad", is_float=True, conversion=REAL,
                             comment="Reference position.")
    velocity: float = signal("Velocity", 32, 32, unit="rad/s", is_float=True, conversion=REAL,
                             comment="Reference velocity.")


@wire_message("REFERENCE_ACCELERATION", 0x20, 8, sender="GATEWAY",
              comment="Recording only: the reference acceleration the axis' controller followed.")
class AccelerationRecord:
    node: int
    acceleration: float = signal("Acceleration", 0, 32, unit="rad/s2", is_float=True,
                                 conversion=REAL, comment="Reference acceleration.")


Record = Union[MachineRecord, ReferenceRecord, AccelerationRecord]
RECORDING = Protocol(
    "recording",
    (MachineRecord.WIRE, ReferenceRecord.WIRE, AccelerationRecord.WIRE),
    nodes=range(1, 128),
    frame_id=lambda ident, node: 0x1A5E0000 | ident << 8 | node,
    extended=True,
)
_SCALING = NodeScaling(motor_counts_per_rev=1, gear_ratio=1.0, rated_torque=1.0, load_counts_per_rev=1)


@lru_cache(maxsize=1)
def _codec() -> Codec:
    # built on first use, not on import: the codec's generated functions import this module
    return Codec({n: _SCALING for n in RECORDING.nodes}, RECORDING)


def machine_frame(state: str | None, enabled: set[int], cycle: int) -> can.Message:
    code = MachineRecordState[state.upper()] if state and state.upper() in MachineRecordState.__members__ \
        else MachineRecordState.NONE
    return _codec().encode(MachineRecord(code, sum(1 << (n - 1) for n in enabled if 1 <= n <= 16),
                                       cycle & 0xFFFFFFFF))


def reference_frames(node: int, position: float, velocity: float, acceleration: float) -> list[can.Message]:
    try:
        return [_codec().encode(ReferenceRecord(node, position, velocity)),
                _codec().encode(AccelerationRecord(node, acceleration))]
    except EncodeError:
        return []  # a reference no float32 holds is not recorded (the axis faults on it anyway)


def parse(frame: can.Message) -> Record | None:
    """A record, or None for any other frame (a malformed record is None too: recordings are
    read, not trusted)."""
    try:
        return _codec().decode(frame)
    except DecodeError:
        return None


def machine_state(record: MachineRecord) -> str | None:
    return None if record.state == MachineRecordState.NONE else record.state.name.lower()
