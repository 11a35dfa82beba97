"""Write dbc/lashgate.dbc from the one table below.

The protocol repeats the same five messages for each of the six drive nodes, so the DBC is
generated rather than typed 30 times. `python dbc/generate.py` rewrites the file; the test
suite checks that the checked-in file is what this script produces.

Layout follows the CANopen predefined connection set (CiA 301) so that candump reads
familiar: SYNC 0x080, EMCY 0x080+n, TPDO1 0x180+n (feedback), RPDO1 0x200+n (command),
TPDO2 0x280+n (load encoder), heartbeat 0x700+n. All payloads are little-endian (Intel).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

NODES = range(1, 7)
GATEWAY_NODE = 0x7F


@dataclass(frozen=True)
class Sig:
    name: str
    start: int
    length: int
    signed: bool
    factor: float
    unit: str
    comment: str
    choices: tuple[tuple[int, str], ...] = ()

    def bounds(self) -> tuple[float, float]:
        if self.signed:
            lo, hi = -(1 << (self.length - 1)), (1 << (self.length - 1)) - 1
        else:
            lo, hi = 0, (1 << self.length) - 1
        return lo * self.factor, hi * self.factor


@dataclass(frozen=True)
class Msg:
    name: str
    base_id: int
    dlc: int
    sender: str
    comment: str
    signals: tuple[Sig, ...]


ALIVE = Sig("AliveCounter", 0, 8, False, 1, "",
            "Increments by one (mod 256) with every frame of this message; a gap means lost frames.")

FEEDBACK = Msg(
    "FEEDBACK", 0x180, 8, "DRIVE",
    "Drive feedback (TPDO1), sent by drive n in answer to every SYNC. Position and velocity are "
    "of the motor shaft; the gateway refers them to the gearbox output with the axis' gear ratio.",
    (
        Sig("MotorPosition", 0, 32, True, 1, "counts",
            "Motor shaft encoder position in counts (counts per motor revolution in the axis config). "
            "Wraps modulo 2^32; the gateway unwraps it."),
        Sig("MotorVelocity", 32, 16, True, 0.01, "rad/s",
            "Motor shaft speed, filtered difference of the encoder position. Range +-327.67 rad/s (3129 rpm)."),
        Sig("DriveState", 48, 2, False, 1, "",
            "Power stage state.", ((0, "Disabled"), (1, "Enabled"), (2, "Fault"), (3, "Reserved"))),
        Sig("TorqueSaturated", 50, 1, False, 1, "",
            "1 while the torque reference is clipped at the drive's peak torque."),
        Sig("WatchdogTripped", 51, 1, False, 1, "",
            "1 after the drive zeroed torque because command frames stopped arriving; cleared by FaultReset."),
        Sig(ALIVE.name, 56, 8, False, 1, "", ALIVE.comment),
    ),
)

LOAD_FEEDBACK = Msg(
    "LOAD_FEEDBACK", 0x280, 5, "DRIVE",
    "Optional load-side encoder (TPDO2), sent by drive n after FEEDBACK when the axis has a load encoder.",
    (
        Sig("LoadPosition", 0, 32, True, 1, "counts",
            "Load (gearbox output) encoder position in counts (counts per output revolution in the axis config)."),
        Sig(ALIVE.name, 32, 8, False, 1, "", ALIVE.comment),
    ),
)

COMMAND = Msg(
    "COMMAND", 0x200, 4, "GATEWAY",
    "Torque command (RPDO1) from the gateway to drive n, one per cycle. Every frame feeds the drive's "
    "command watchdog; without one for the configured timeout the drive zeroes torque and faults.",
    (
        Sig("TargetTorque", 0, 16, True, 0.1, "permille",
            "Torque reference in per mille of the axis' rated output torque (CiA 402 0x6071 style), "
            "0.1 permille steps, range +-3276.7 permille (+-3.28 x rated). Positive drives the load positive."),
        Sig("Enable", 16, 1, False, 1, "",
            "1: power stage on, follow TargetTorque. 0: power stage off, zero torque."),
        Sig("FaultReset", 17, 1, False, 1, "",
            "1: clear a latched drive fault (the drive returns to Disabled). Ignored unless in Fault."),
        Sig(ALIVE.name, 24, 8, False, 1, "", ALIVE.comment),
    ),
)

EMCY = Msg(
    "EMCY", 0x080, 8, "DRIVE",
    "Emergency (CiA 301 EMCY) from drive n, sent once when it enters Fault and once (code 0) on reset.",
    (
        Sig("ErrorCode", 0, 16, False, 1, "", "CiA 301 emergency error code.",
            ((0x0000, "NoError"), (0x2310, "OverCurrent"), (0x5000, "DeviceHardware"),
             (0x6100, "InternalSoftware"), (0x7305, "EncoderFault"), (0x8130, "CommandTimeout"),
             (0x8611, "FollowingError"))),
        Sig("ErrorRegister", 16, 8, False, 1, "", "CiA 301 error register (0x1001); bit 0 generic error."),
    ),
)

HEARTBEAT = Msg(
    "HEARTBEAT", 0x700, 1, "DRIVE",
    "NMT heartbeat (CiA 301) of drive n, sent at the drive's heartbeat period.",
    (
        Sig("NmtState", 0, 8, False, 1, "", "NMT state.",
            ((0, "BootUp"), (4, "Stopped"), (5, "Operational"), (127, "PreOperational"))),
    ),
)

SETPOINT = Msg(
    "SETPOINT", 0x300, 5, "MOTION",
    "Motion setpoint for axis n (RPDO2 range) from the motion software to the gateway: the CAN "
    "alternative to the UDP input (input.source = can). The gateway soft-limits and rate-limits it.",
    (
        Sig("TargetPosition", 0, 32, True, 1e-6, "rad",
            "Load-side target position of axis n from its zero, 1 microradian steps, range +-2147 rad."),
        Sig("SetpointCounter", 32, 8, False, 1, "",
            "Increments by one (mod 256) with every setpoint of this axis; an older or repeated one is dropped."),
    ),
)

PER_NODE = (FEEDBACK, LOAD_FEEDBACK, COMMAND, EMCY, HEARTBEAT, SETPOINT)

SYNC = Msg(
    "SYNC", 0x080, 1, "GATEWAY",
    "SYNC from the gateway, once per control cycle. Every drive samples its encoders and answers "
    "with FEEDBACK (and LOAD_FEEDBACK).",
    (Sig("SyncCounter", 0, 8, False, 1, "", "Cycle counter, increments by one (mod 256) every SYNC."),),
)

GATEWAY_HEARTBEAT = Msg(
    "GATEWAY_HEARTBEAT", 0x700 + GATEWAY_NODE, 2, "GATEWAY",
    "Heartbeat of the gateway (node 127).",
    (
        Sig("NmtState", 0, 8, False, 1, "", "NMT state.",
            ((0, "BootUp"), (4, "Stopped"), (5, "Operational"), (127, "PreOperational"))),
        Sig("GatewayState", 8, 8, False, 1, "", "Gateway machine state.",
            ((0, "Starting"), (1, "Running"), (2, "Fault"), (3, "Stopping"))),
    ),
)


def _fmt(x: float) -> str:
    return f"{x:.10g}"


def render() -> str:
    drives = [f"DRIVE{n}" for n in NODES]
    lines = [
        'VERSION "lashgate 1"',
        "",
        "NS_ :",
        "    CM_",
        "    VAL_",
        "",
        "BS_:",
        "",
        "BU_: GATEWAY MOTION " + " ".join(drives),
        "",
    ]
    comments: list[str] = [
        'CM_ "lashgate native drive protocol. Classic CAN, 11-bit IDs, little-endian payloads. '
        'Bus budget per cycle (worst-case bit stuffing, linux/can/length.h): SYNC 65 bits, COMMAND 95, '
        'FEEDBACK 135, LOAD_FEEDBACK 105. 3 axes with load encoders at 500 Hz use 54 % of 1 Mbit/s; '
        'without load encoders 38 %. 3 axes at 1 kHz without load encoders use 76 %.";',
    ]
    values: list[str] = []

    def emit(msg: Msg, frame_id: int, name: str, sender: str, receivers: str) -> None:
        lines.append(f"BO_ {frame_id} {name}: {msg.dlc} {sender}")
        for s in msg.signals:
            lo, hi = s.bounds()
            sign = "-" if s.signed else "+"
            lines.append(
                f' SG_ {s.name} : {s.start}|{s.length}@1{sign} ({_fmt(s.factor)},0) '
                f'[{_fmt(lo)}|{_fmt(hi)}] "{s.unit}" {receivers}'
            )
            comments.append(f'CM_ SG_ {frame_id} {s.name} "{s.comment}";')
            if s.choices:
                pairs = " ".join(f'{v} "{label}"' for v, label in s.choices)
                values.append(f"VAL_ {frame_id} {s.name} {pairs} ;")
        lines.append("")
        comments.append(f'CM_ BO_ {frame_id} "{msg.comment}";')

    emit(SYNC, SYNC.base_id, SYNC.name, "GATEWAY", ",".join(drives))
    emit(GATEWAY_HEARTBEAT, GATEWAY_HEARTBEAT.base_id, GATEWAY_HEARTBEAT.name, "GATEWAY", ",".join(drives))
    for n in NODES:
        for msg in PER_NODE:
            sender = msg.sender if msg.sender in ("GATEWAY", "MOTION") else f"DRIVE{n}"
            receiver = f"DRIVE{n}" if msg.sender == "GATEWAY" else "GATEWAY"
            emit(msg, msg.base_id + n, f"{msg.name}_{n}", sender, receiver)
    return "\n".join(lines + comments + [""] + values) + "\n"


DBC_PATH = Path(__file__).with_name("lashgate.dbc")

if __name__ == "__main__":
    DBC_PATH.write_text(render(), encoding="ascii")
    sys.stdout.write(f"wrote {DBC_PATH}\n")
