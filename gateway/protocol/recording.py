"""What the gateway was asked to do, written into its own recordings beside the frames: one
REFERENCE record per axis and cycle (the reference position, velocity and acceleration the
controller followed) and one MACHINE record per cycle (the supervisor's state, the enabled
axes). They are ordinary CAN frames with 29-bit identifiers, which no drive profile uses (every
profile's frames are 11-bit), so any python-can reader and every log format keep them; they are
written to the log only, never sent on the bus.

    REFERENCE     0x1A5E1000 | node   float32 position (rad), float32 velocity (rad/s)
    REFERENCE_A   0x1A5E2000 | node   float32 acceleration (rad/s²), 4 bytes 0
    MACHINE       0x1A5E0000          u8 machine state (MACHINE_STATES' index; 255: none),
                                      u8 0, u16 enabled nodes (bit n-1: node n), u32 cycle
(little-endian). Floats, not scaled integers: a compensator that differentiates its reference
would turn a quantum of velocity into torque noise in the replay, and the replay is to give back
what the session commanded.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass

import can

REFERENCE_BASE, ACCELERATION_BASE, MACHINE_ID = 0x1A5E1000, 0x1A5E2000, 0x1A5E0000
MACHINE_STATES = ("starting", "parking", "parked", "running", "estop", "fault", "stopping")
_REF = struct.Struct("<ff")
_ACC = struct.Struct("<fxxxx")
_MACHINE = struct.Struct("<BBHI")


@dataclass(frozen=True)
class ReferenceRecord:
    node: int
    position: float  # rad
    velocity: float  # rad/s
    acceleration: float | None  # rad/s² (its own record; None until joined with it)


@dataclass(frozen=True)
class AccelerationRecord:
    node: int
    acceleration: float  # rad/s²


@dataclass(frozen=True)
class MachineRecord:
    state: str | None
    enabled: frozenset[int]
    cycle: int


def reference_frames(node: int, position: float, velocity: float, acceleration: float) -> list[can.Message]:
    return [can.Message(arbitration_id=REFERENCE_BASE | node, data=_REF.pack(position, velocity), is_extended_id=True),
            can.Message(arbitration_id=ACCELERATION_BASE | node, data=_ACC.pack(acceleration), is_extended_id=True)]


def machine_frame(state: str | None, enabled: set[int], cycle: int) -> can.Message:
    code = MACHINE_STATES.index(state) if state in MACHINE_STATES else 255
    mask = sum(1 << (n - 1) for n in enabled if 1 <= n <= 16)
    return can.Message(arbitration_id=MACHINE_ID, data=_MACHINE.pack(code, 0, mask, cycle & 0xFFFFFFFF),
                       is_extended_id=True)


def parse(frame: can.Message) -> ReferenceRecord | AccelerationRecord | MachineRecord | None:
    """A record, or None for any other frame (a malformed record is None too: recordings are
    read, not trusted)."""
    if not frame.is_extended_id:
        return None
    ident, data = frame.arbitration_id, bytes(frame.data)
    if ident & ~0x7F == REFERENCE_BASE and len(data) == _REF.size:
        p, v = _REF.unpack(data)
        return ReferenceRecord(ident & 0x7F, p, v, None)
    if ident & ~0x7F == ACCELERATION_BASE and len(data) == _ACC.size:
        return AccelerationRecord(ident & 0x7F, _ACC.unpack(data)[0])
    if ident == MACHINE_ID and len(data) == _MACHINE.size:
        code, _, mask, cycle = _MACHINE.unpack(data)
        return MachineRecord(MACHINE_STATES[code] if code < len(MACHINE_STATES) else None,
                             frozenset(n + 1 for n in range(16) if mask >> n & 1), cycle)
    return None
