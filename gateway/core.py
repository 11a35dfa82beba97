"""GatewayCore: owns the axes and speaks the protocol. Sans-I/O.

on_tick(t) starts a cycle: watchdogs, SYNC, heartbeat. Every FEEDBACK that answers it is turned
at once into that axis' COMMAND (so the loop delay is one bus round trip, not a cycle). An axis
whose feedback did not come gets its (zero-torque) command at the next tick unless it is
enabled; an enabled axis without feedback sends nothing and its feedback watchdog decides.
"""

from __future__ import annotations

from typing import Callable, Protocol

import can

from gateway.axis import Axis, AxisState
from gateway.config import MachineConfig
from gateway.control import Reference, make_controller
from gateway.protocol import (
    AxisSetpoint,
    Codec,
    DriveFeedback,
    Emergency,
    GatewayHeartbeat,
    GatewayState,
    Heartbeat,
    LoadFeedback,
    NmtState,
    Sync,
)
from gateway.protocol.port import Port
from gateway.protocol.scaling import codec_for


class ReferenceSource(Protocol):
    def reference(self, axis: str, t: float) -> Reference: ...


class GatewayCore:
    def __init__(self, cfg: MachineConfig, references: ReferenceSource, codec: Codec | None = None):
        self.cfg = cfg
        self.codec = codec or codec_for(cfg)
        self.references = references
        self.period = 1.0 / cfg.cycle_hz
        self.axes = {
            name: Axis(name, ax, make_controller(ax, self.period), self.codec.position_span(ax.node),
                       self.codec.load_position_span(ax.node), self.period)
            for name, ax in cfg.axes.items()
        }
        self.by_node = {a.node: a for a in self.axes.values()}
        self.cycle_t = 0.0
        self.cycles = 0
        self._next_heartbeat = 0.0
        self.port = Port(self.codec)
        self.drive_heartbeats: dict[int, NmtState] = {}
        self.on_setpoint: Callable[[str, AxisSetpoint, float], None] | None = None  # CAN setpoints go here

    # -------------------------------------------------------------- requests
    def enable(self, t: float) -> None:
        for a in self.axes.values():
            a.request_enable(t)

    def disable(self) -> None:
        for a in self.axes.values():
            a.request_disable()

    def reset(self) -> None:
        for a in self.axes.values():
            a.request_reset()

    @property
    def state(self) -> GatewayState:
        return GatewayState.FAULT if any(a.state == AxisState.FAULT for a in self.axes.values()) else GatewayState.RUNNING

    # ------------------------------------------------------------------ core
    def on_tick(self, t: float) -> list[can.Message]:
        out: list = []
        for a in self.axes.values():
            a.check(t)
            if self.cycles and not a.commanded:
                # this cycle's feedback was incomplete: an enabled axis with motor feedback still
                # gets its command (with last cycle's load position); without it, none is sent
                # and the feedback watchdog decides. Other states always send their zero torque.
                if a.state == AxisState.ENABLED and not a.fresh:
                    a.stats.missed_cycles += 1
                else:
                    out.append(self._command(a))
            a.new_cycle()
        out.append(Sync(self.cycles % 256))
        self.cycle_t = t
        self.cycles += 1
        if t >= self._next_heartbeat:
            out.append(GatewayHeartbeat(NmtState.OPERATIONAL, self.state))
            self._next_heartbeat = t + self.cfg.heartbeat_period
        return self.port.send(out, t)

    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]:
        msg = self.port.receive(frame)
        if msg is None:
            return []
        if isinstance(msg, (DriveFeedback, LoadFeedback)):
            a = self.by_node[msg.node]
            if isinstance(msg, DriveFeedback):
                a.on_feedback(msg, t)
            else:
                a.on_load_feedback(msg, t)
            return self.port.send([self._command(a)], t) if a.ready else []
        if isinstance(msg, Emergency):
            self.by_node[msg.node].on_emergency(msg, t)
        elif isinstance(msg, Heartbeat):
            self.drive_heartbeats[msg.node] = msg.state
        elif isinstance(msg, AxisSetpoint) and self.on_setpoint is not None:
            self.on_setpoint(self.by_node[msg.node].name, msg, t)
        return []

    def _command(self, a: Axis):
        return a.control(self.references.reference(a.name, self.cycle_t), self.cycle_t, self.period)
