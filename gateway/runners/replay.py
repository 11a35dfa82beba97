"""Replay a recorded session into a gateway core, offline: the recorded drive frames go in at
their recorded times, each recorded SYNC ticks the core, and what the core would have commanded
is compared with what was commanded. The feedback is the recording's (open loop): this shows
what another controller would have asked of the same motion, not how the cabin would have moved.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import can

from gateway.config import MachineConfig
from gateway.core import GatewayCore
from gateway.motion import MotionCue
from gateway.protocol import CodecError, Sync, TorqueCommand
from gateway.protocol.scaling import codec_for


@dataclass
class AxisReplay:
    recorded: list[tuple[float, float]] = field(default_factory=list)  # (t, N·m) the session commanded
    replayed: list[tuple[float, float]] = field(default_factory=list)  # (t, N·m) the replayed core commanded

    def difference(self) -> dict:
        """RMS and peak of replayed − recorded torque, cycle by cycle (pairs in order)."""
        pairs = list(zip(self.recorded, self.replayed))
        if not pairs:
            return {"cycles": 0, "rms_difference": None, "peak_difference": None}
        d = [b[1] - a[1] for a, b in pairs]
        rec = [a[1] for a, _ in pairs]
        return {"cycles": len(pairs), "rms_difference": math.sqrt(sum(x * x for x in d) / len(d)),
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
    for f in frames:
        t0 = f.timestamp if t0 is None else t0
        t = f.timestamp - t0
        try:
            msg = codec.decode(f)
        except CodecError:
            continue
        if isinstance(msg, Sync):
            if not enabled:
                core.enable(t)
                enabled = True
            produced = core.on_tick(t)
        elif isinstance(msg, TorqueCommand):
            out[names[msg.node]].recorded.append((t, msg.torque))
            continue
        elif msg is None:
            continue
        else:
            produced = core.on_frame(f, t)
        for p in produced:
            m = codec.decode(p)
            if isinstance(m, TorqueCommand) and m.enable:
                out[names[m.node]].replayed.append((t, m.torque))
    return out
