"""Replay a recorded session into a gateway core, offline: the recorded drive frames go in at
their recorded times, each recorded SYNC ticks the core, and what the core would have commanded
is compared with what was commanded. The feedback is the recording's (open loop): this shows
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
from gateway.protocol import DecodeError, Sync, TorqueCommand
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


def replay(cfg: MachineConfig, frames, references=None) -> dict[str, AxisReplay]:
    """frames: recorded can.Messages in time order (any python-can reader)."""
    codec = codec_for(cfg)
    core = GatewayCore(cfg, references or MotionCue(cfg), codec)
    names = {ax.node: n for n, ax in cfg.axes.items()}
    out = {n: AxisReplay() for n in cfg.axes}
    t0 = None
    enabled = False
    cycle = -1  # the recorded SYNC the frames that follow belong to
    for f in frames:
        t0 = f.timestamp if t0 is None else t0
        t = f.timestamp - t0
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
    return out
