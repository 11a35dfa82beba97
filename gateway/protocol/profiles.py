"""Drive profiles: the protocol a drive speaks, selected per axis (`[axis.NAME.drive] profile`).

A profile is a protocol description (gateway.protocol.model) with what the gateway needs to
know about it beside the frames. The registry is the one list of profiles; the configuration
check refuses a machine whose axes' profiles give one frame ID two meanings.
"""

from __future__ import annotations

from dataclasses import dataclass

from gateway.protocol.cia402.messages import CIA402
from gateway.protocol.model import Protocol
from gateway.protocol.native import NATIVE
from gateway.protocol.odrive.messages import ODRIVE


@dataclass(frozen=True)
class Profile:
    name: str
    protocol: Protocol
    summary: str
    command: str  # the message a cycle sends each drive
    feedback: tuple[str, ...]  # the messages each drive answers a SYNC with (the load's where it has one)
    load_feedback: str | None  # the one of them that exists only with a load encoder
    synchronous: bool = True  # feedback answers the gateway's SYNC (else it comes at the drive's own rate)
    load_encoder: bool = True  # the protocol can carry a load encoder
    command_delay_cycles: int = 0  # cycles a command waits in the drive before it takes effect (CiA 402: the next SYNC)
    reports: tuple[tuple[str, str], ...] = ()  # (message, DriveConfig field of its rate in Hz) sent at the drive's rate


PROFILES: dict[str, Profile] = {
    p.name: p for p in (
        Profile("native", NATIVE, "lashgate's own frame set (dbc/lashgate.dbc): SYNC, FEEDBACK, COMMAND, "
                                  "LOAD_FEEDBACK, EMCY, heartbeats",
                command="COMMAND", feedback=("FEEDBACK", "LOAD_FEEDBACK"), load_feedback="LOAD_FEEDBACK"),
        Profile("cia402", CIA402, "CANopen CiA 402 drives in cyclic synchronous torque: RPDO1 controlword and "
                                  "target torque, TPDO1 statusword and position, TPDO2 velocity and load encoder",
                command="RPDO1", feedback=("TPDO1", "TPDO2"), load_feedback=None, command_delay_cycles=1),
        Profile("odrive", ODRIVE, "ODrive CANSimple (firmware 0.6.x): Set_Input_Torque, encoder estimates at the "
                                  "drive's own rate, heartbeats; no SYNC",
                command="SET_INPUT_TORQUE", feedback=("GET_ENCODER_ESTIMATES",), load_feedback=None,
                synchronous=False, load_encoder=False, reports=(("GET_TORQUES", "torques_rate"),)),
    )
}


def profile(name: str) -> Profile:
    try:
        return PROFILES[name]
    except KeyError:
        raise KeyError(f"unknown drive profile {name!r}; known: {', '.join(sorted(PROFILES))}") from None


def id_collisions(axes: list[tuple[str, str, int]]) -> list[str]:
    """What is wrong with putting these (axis name, profile name, node) on one bus: every frame ID
    that two messages would share, named by both; empty when none."""
    owners: dict[int, str] = {}
    problems: list[str] = []
    shared_done: set[str] = set()
    for axis, name, node in axes:
        p = profile(name)
        ids = {i: f"{m} of axis {axis!r} ({name})" for i, m in p.protocol.frame_ids(node).items()}
        if name not in shared_done:  # the gateway-level messages, once per profile
            shared_done.add(name)
            ids.update({i: f"{m} ({name})" for i, m in p.protocol.shared_ids().items()})
        for frame_id, what in ids.items():
            if frame_id in owners:
                problems.append(f"frame ID 0x{frame_id:03X} would be both {owners[frame_id]} and {what}")
            else:
                owners[frame_id] = what
    return problems
