"""The motion software's side of input.source = can: SETPOINT frames of a reference source, one
per axis every tick, signed with a key in the session the gateway's heartbeat announces
(setpoint_mac). Sans-I/O: frames and times in, frames out. `lashgate send-motion` runs it on a
bus; the tests put it beside the gateway in lock-step."""

from __future__ import annotations

from typing import Callable

import can

from gateway.config import MachineConfig
from gateway.fieldbus.codec import codec_for
from gateway.motion.setpoint_mac import COUNTER_SPAN, SetpointSigner
from gateway.protocol import AxisSetpoint, DecodeError, GatewayHeartbeat


class SetpointSender:
    """`positions(t)`: each axis' target (rad, in the config's axis order) at t. With a key,
    nothing goes out until a heartbeat has named the session; without one, the frames are
    unsigned (MAC 0), for a gateway with input.trusted_bus."""

    def __init__(self, cfg: MachineConfig, positions: Callable[[float], list[float]], key: bytes | None = None):
        self.codec = codec_for(cfg)
        self.nodes = [a.node for a in cfg.axes.values()]
        self.positions = positions
        self.signer = SetpointSigner(key) if key is not None else None
        self._count = 0  # unsigned: one counter for every axis
        self.sent = 0
        self.waiting = 0  # ticks with nothing sent: no session heard yet

    @property
    def session(self) -> int | None:
        return self.signer.session if self.signer is not None else None

    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]:
        if self.signer is not None:
            try:
                msg = self.codec.decode(frame)
            except DecodeError:
                return []
            if isinstance(msg, GatewayHeartbeat):
                self.signer.on_heartbeat(msg)
        return []

    def on_tick(self, t: float) -> list[can.Message]:
        targets = zip(self.nodes, self.positions(t))
        if self.signer is None:
            msgs = [AxisSetpoint(node, p, self._count % COUNTER_SPAN) for node, p in targets]
            self._count += 1
        else:
            signed = [self.signer.sign(node, p) for node, p in targets]
            msgs = [m for m in signed if m is not None]
            self.waiting += not msgs
        self.sent += len(msgs)
        return [self.codec.encode(m, t) for m in msgs]
