"""Replay a recorded session into a gateway core, offline: the recorded drive frames go in at
their recorded times, each recorded SYNC ticks the core, and what the core would have commanded
is compared with what was commanded. Time counts from the first recorded SYNC (a capture taken
with candump starts with the drives' heartbeats, seconds before the gateway's first cycle);
what came before it goes in at time 0. The references the core follows are the ones the gateway
recorded beside its frames (gateway.protocol.recording: each cycle's reference, held until the
next), so a parked or a service session replays what it was asked; a recording without them
(a candump capture) is replayed against the machine's built-in cue, and says so. The feedback is the recording's (open loop): this shows
what another controller would have asked of the same motion, not how the cabin would have moved.
With the session's own controller the commands come back to the wire's quantum (0.03 N·m RMS),
unless the log's microsecond timestamps move a gap crossing by a cycle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field


from gateway.config import MachineConfig
from gateway.core import GatewayCore
from gateway.motion import MotionCue
from gateway.control.base import Reference
from gateway.protocol import DecodeError, Sync, TorqueCommand
from gateway.protocol.recording import AccelerationRecord, MachineRecord, ReferenceRecord, machine_state, parse
from gateway.fieldbus.codec import codec_for


@dataclass
class AxisReplay:
    recorded: dict[int, float] = field(default_factory=dict)  # cycle -> N·m the session commanded
    replayed: dict[int, float] = field(default_factory=dict)  # cycle -> N·m the replayed core commanded

    def difference(self) -> dict:
        """RMS and peak of replayed − recorded torque over the cycles both commanded in."""
        cycles = sorted(self.recorded.keys() & self.replayed.keys())
        if not cycles:
            return {"cycles": 0, "rms_difference": None, "peak_difference": None, "recorded_torque_rms": None}
        d = [self.replayed[c] - self.recorded[c] for c in cycles]
        rec = [self.recorded[c] for c in cycles]
        return {"cycles": len(cycles), "rms_difference": math.sqrt(sum(x * x for x in d) / len(d)),
                "peak_difference": max(abs(x) for x in d),
                "recorded_torque_rms": math.sqrt(sum(x * x for x in rec) / len(rec))}


class RecordedReferences:
    """The references a recording holds, per node: each held from its time to the next."""

    def __init__(self, records: dict[int, list[list[float]]], nodes: dict[str, int]):
        self.records, self.nodes = records, nodes  # node -> [[t, position, velocity, acceleration], ...]
        self._cursor = {n: 0 for n in records}

    def reference(self, axis: str, t: float) -> Reference:
        node = self.nodes[axis]
        rows = self.records.get(node)
        if not rows:
            return Reference()
        i = self._cursor[node]
        while i + 1 < len(rows) and rows[i + 1][0] <= t + 1e-9:
            i += 1
        while i > 0 and rows[i][0] > t + 1e-9:
            i -= 1
        self._cursor[node] = i
        _, position, velocity, acceleration = rows[i]
        return Reference(position, velocity, acceleration)


@dataclass
class Replay:
    axes: dict[str, AxisReplay]
    references: str  # "recorded" or "built-in cue"
    machine_states: list[str]  # the recorded machine states, in their order (empty: none recorded)
    skipped_before_sync: float  # s of the recording before its first SYNC


def replay(cfg: MachineConfig, frames, references=None) -> Replay:
    """frames: recorded can.Messages in the order they were logged (any python-can reader)."""
    codec = codec_for(cfg)
    names = {ax.node: n for n, ax in cfg.axes.items()}
    first_sync = None
    records: dict[int, list[list[float]]] = {}
    states: list[str] = []
    for f in frames:
        rec = parse(f)
        if isinstance(rec, ReferenceRecord):
            records.setdefault(rec.node, []).append([f.timestamp, rec.position, rec.velocity, 0.0])
        elif isinstance(rec, AccelerationRecord) and records.get(rec.node):
            records[rec.node][-1][3] = rec.acceleration  # it follows its REFERENCE
        elif isinstance(rec, MachineRecord):
            state = machine_state(rec)
            if state and (not states or states[-1] != state):
                states.append(state)
        elif first_sync is None and not f.is_extended_id:
            try:
                if isinstance(codec.decode(f), Sync):
                    first_sync = f.timestamp
            except DecodeError:
                pass
    t0 = first_sync if first_sync is not None else (frames[0].timestamp if frames else 0.0)
    for rows in records.values():
        rows[:] = sorted(([t - t0, *rest] for t, *rest in rows), key=lambda row: row[0])
    if references is None:
        references = RecordedReferences(records, {n: ax.node for n, ax in cfg.axes.items()}) if records else \
            MotionCue(cfg)
    core = GatewayCore(cfg, references, codec)
    out = {n: AxisReplay() for n in cfg.axes}
    enabled = False
    cycle = -1  # the recorded SYNC the frames that follow belong to
    for f in frames:
        if f.is_extended_id:
            continue
        t = max(0.0, f.timestamp - t0)
        try:
            msg = codec.decode(f)
        except DecodeError:
            continue
        if isinstance(msg, Sync):
            cycle += 1
            if not enabled:
                core.enable(t)
                enabled = True
            produced = core.on_tick(t)
            core.after_tick()
        elif isinstance(msg, TorqueCommand):
            if msg.enable:
                out[names[msg.node]].recorded[cycle] = msg.torque
            continue
        elif msg is None:
            continue
        else:
            produced = core.on_frame(f, t)
        for p in produced:
            m = codec.decode(p)
            if isinstance(m, TorqueCommand) and m.enable:
                out[names[m.node]].replayed[cycle] = m.torque
    return Replay(out, "recorded" if isinstance(references, RecordedReferences) else "built-in cue", states,
                  0.0 if first_sync is None else first_sync - frames[0].timestamp)
