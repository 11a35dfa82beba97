"""Drive profiles: the protocol a drive speaks, selected per axis (`[axis.NAME.drive] profile`).

A profile is a protocol description (gateway.protocol.model) with what the gateway needs to
know about it beside the frames. The registry is the one list of profiles; the configuration
check refuses a machine whose axes' profiles give one frame ID two meanings.
"""

from __future__ import annotations

from dataclasses import dataclass

from gateway.protocol.model import Protocol
from gateway.protocol.native import NATIVE


@dataclass(frozen=True)
class Profile:
    name: str
    protocol: Protocol
    summary: str


PROFILES: dict[str, Profile] = {
    p.name: p for p in (
        Profile("native", NATIVE, "lashgate's own frame set (dbc/lashgate.dbc): SYNC, FEEDBACK, COMMAND, "
                                  "LOAD_FEEDBACK, EMCY, heartbeats"),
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
