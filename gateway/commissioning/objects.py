"""The CiA 301/402 objects lashgate reads and writes on a CiA 402 drive, and why.

One table, used by the checks, the configuration and the documentation (`lashgate drives
info` prints it with --objects)."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class DriveObject:
    index: int
    sub: int
    name: str
    why: str


OBJECTS = (
    DriveObject(0x1000, 0, "device type", "a CiA 402 drive has 402 in its low 16 bits"),
    DriveObject(0x1018, 1, "vendor ID", "identity: told to the user, compared with the EDS"),
    DriveObject(0x1018, 2, "product code", "identity"),
    DriveObject(0x1018, 3, "revision", "identity"),
    DriveObject(0x1018, 4, "serial number", "identity"),
    DriveObject(0x6502, 0, "supported drive modes", "bit 9: cyclic synchronous torque (CST)"),
    DriveObject(0x6076, 0, "motor rated torque", "0x6071 is in per mille of it (mN·m at the motor)"),
    DriveObject(0x608F, 1, "encoder increments", "position counts per motor revolution"),
    DriveObject(0x1600, 0, "RPDO1 mapping", "controlword 0x6040, target torque 0x6071"),
    DriveObject(0x1A00, 0, "TPDO1 mapping", "statusword 0x6041, position actual 0x6064"),
    DriveObject(0x1A01, 0, "TPDO2 mapping", "velocity actual 0x606C, load encoder 0x60E4.1 (without one: "
                "position actual 0x6064 in its place, ignored)"),
    DriveObject(0x1800, 2, "TPDO1 transmission type", "1: on every SYNC"),
    DriveObject(0x60C2, 1, "interpolation period", "the cycle (value, with 0x60C2.2 = -3: ms)"),
    DriveObject(0x6060, 0, "modes of operation", "10: CST, confirmed in 0x6061"),
    DriveObject(0x1017, 0, "producer heartbeat time", "the drive's heartbeat, watched by the gateway"),
    DriveObject(0x1016, 1, "consumer heartbeat time", "the drive watches the gateway's heartbeat (node 127)"),
    DriveObject(0x605A, 0, "quick stop option code", "2: a quick stop ends at rest, switch on disabled"),
    DriveObject(0x605E, 0, "fault reaction option code", "2: a fault (a lost gateway) ends at rest"),
)

# lashgate's cyclic mapping (gateway.protocol.cia402): mapping object -> (index, sub, bits) entries
MAPPING = {
    0x1600: ((0x6040, 0, 16), (0x6071, 0, 16)),
    0x1A00: ((0x6041, 0, 16), (0x6064, 0, 32)),
    0x1A01: ((0x606C, 0, 32), (0x60E4, 1, 32)),
}
LOAD_STAND_IN = (0x6064, 0, 32)  # TPDO2's load field on a drive without a load encoder: every CiA 402 drive has it


def mapping_for(has_load_encoder: bool) -> dict[int, tuple[tuple[int, int, int], ...]]:
    """lashgate's cyclic mapping for a drive with or without a load encoder. A drive without one
    may have no 0x60E4 to map: its TPDO2 carries position actual 0x6064 in the load encoder's
    place, so the frame keeps its 8 bytes; the gateway ignores that field there."""
    if has_load_encoder:
        return MAPPING
    return {**MAPPING, 0x1A01: (MAPPING[0x1A01][0], LOAD_STAND_IN)}


def entry_value(index: int, sub: int, bits: int) -> int:
    """A mapping entry as its object holds it (CiA 301): index, sub-index and length in bits."""
    return index << 16 | sub << 8 | bits


COMMUNICATION = {0x1600: 0x1400, 0x1A00: 0x1800, 0x1A01: 0x1801}
CST_BIT = 1 << 9
CST = 10
