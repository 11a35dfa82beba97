"""GatewayCore: owns the axes and speaks the protocol. Sans-I/O.

on_tick(t) starts a cycle: watchdogs, SYNC, heartbeat. Every FEEDBACK that answers it is turned
at once into that axis' COMMAND (so the loop delay is one bus round trip, not a cycle). An axis
whose feedback did not come gets its (zero-torque) command at the next tick unless it is
enabled; an enabled axis without feedback sends nothing and its feedback watchdog decides.

`stop()` starts the end of a run: every axis disabled, and nothing enables again (the gateway's
heartbeat says STOPPING). `failsafe()` gives the frames that cut every drive (zero torque,
Enable=0) without touching the axes' logic, for a runner whose core just raised.

The gateway is the only master of its bus: SYNC and COMMAND frames on its own IDs that it did
not send (its own frames come back on transports that echo them, and are told apart by content)
fault every axis with "another master on the bus".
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
    TorqueCommand,
)
from gateway.protocol.echo import OwnFrames
from gateway.protocol.native import SYNC_COUNTER_SPAN
from gateway.protocol.port import Port
from gateway.fieldbus.codec import codec_for
from gateway.fieldbus.links import LinkFault, link_for
from gateway.protocol.recording import machine_frame, reference_frames
from gateway.protocol.profiles import profile


class ReferenceSource(Protocol):
    def reference(self, axis: str, t: float) -> Reference: ...


class GatewayCore:
    def __init__(self, cfg: MachineConfig, references: ReferenceSource, codec: Codec | None = None):
        self.cfg = cfg
        self.codec = codec or codec_for(cfg)
        self.references = references
        self.period = 1.0 / cfg.cycle_hz
        synchronous = all(profile(ax.drive.profile).synchronous for ax in cfg.axes.values())
        self.axes = {  # feedback that answers SYNC is sampled once a cycle; other feedback is timed by arrival
            name: Axis(name, ax, make_controller(ax, self.period), self.codec.position_span(ax.node),
                       self.codec.load_position_span(ax.node), self.period if synchronous else None,
                       profile(ax.drive.profile).command_delay_cycles * self.period,
                       ax.drive.feedback_period(self.period))
            for name, ax in cfg.axes.items()
        }
        self.by_node = {a.node: a for a in self.axes.values()}
        self.cycle_t = 0.0
        self._cycle_references: dict[str, Reference] = {}  # the references of the cycle under way (_reference)
        self.cycles = 0
        self._next_heartbeat = 0.0
        self.link = link_for(cfg)  # the drive profile's frames to and from the axes' messages
        self.drive_heartbeats: dict[int, NmtState] = {}
        self.on_setpoint: Callable[[str, AxisSetpoint, float], None] | None = None  # CAN setpoints go here
        self.setpoint_session = 0  # the session signed SETPOINT frames use, in the heartbeat (0: unsigned)
        self._announced_session = 0
        self.stopping = False
        self.records: list | None = None  # [] to have each cycle's references noted for a recording
        self.foreign_master_frames = 0  # SYNC or COMMAND frames on our IDs that we did not send
        self.last_foreign_master: str | None = None
        # on a transport that echoes, our SYNC and COMMAND frames of the last 64 cycles, so that an
        # echo of one, even taken late on a busy host, is not taken for another master (the port
        # drops such echoes undecoded); on one that does not, every frame on our IDs that comes in
        # is another master's, also one equal to a frame of ours (none is remembered)
        kinds = {m.name for m in self.codec.protocol.messages}
        master_ids = frozenset(self.codec.frame_id(kind, node) for kind, node in
                               ([("SYNC", 0)] if "SYNC" in kinds else [])
                               + [(self.link.command_kind, a.node) for a in self.axes.values()])
        self.port = Port(self.codec, OwnFrames(master_ids, 64 * (len(self.axes) + 1))
                         if cfg.bus.echoes_own_frames else None)

    # -------------------------------------------------------------- requests
    def enable(self, t: float) -> None:
        if self.stopping:  # nothing enables once a stop began
            return
        for a in self.axes.values():
            a.request_enable(t)

    def start_enabled(self, axis: str, torque: float, t: float) -> None:
        """Begin a run with this axis (and its drive, as its link knows it) already enabled at this
        torque: a run that starts in steady state, as the bench's do."""
        a = self.axes[axis]
        a.start_enabled(torque, t)
        self.link.start_enabled(a.node)

    def disable(self) -> None:
        for a in self.axes.values():
            a.request_disable()

    def stop(self) -> None:
        """The run ends: every axis disabled from now on, for good."""
        self.stopping = True
        self.disable()

    def bus_counters(self) -> dict:
        """What the core counted of the bus, for summaries and the status socket."""
        return {"bad_frames": self.port.bad_frames, "foreign_master_frames": self.foreign_master_frames,
                "last_foreign_master": self.last_foreign_master}

    def fault_all(self, reason: str) -> None:
        for a in self.axes.values():
            a.fault(reason)

    def sync_age(self, age: float) -> None:
        """The runner ticks the next cycle `age` s after its SYNC went out (SYNC from the kernel's
        broadcast manager, which a loop held up by its host falls behind): the drives' samples
        of that cycle are that old, and an axis whose feedback timeout they exceed faults."""
        for a in self.axes.values():
            a.check_sample_age(age)

    def sync_sequence(self) -> list[can.Message]:
        """The SYNC frames this core sends, one per cycle, in the order they repeat (for the
        kernel's broadcast manager to send instead: gateway/runners/kernel_sync.py)."""
        return [self.codec.encode(m, 0.0) for m in self.link.sync_messages()]

    def failsafe(self, t: float) -> list[can.Message]:
        """Zero torque with Enable=0 for every drive, built from nothing but the nodes and the codec."""
        commands = [TorqueCommand(a.node, 0.0, False, False, a.next_alive()) for a in self.axes.values()]
        return [self.codec.encode(m, t) for m in self.link.outgoing(commands)]

    def estop(self) -> None:
        """Every axis disabled at once; a profile that has one sends its quick stop (CiA 402)."""
        self.link.quick_stop = True
        self.disable()

    def reset(self) -> None:
        self.link.quick_stop = False
        for a in self.axes.values():
            a.request_reset()

    @property
    def state(self) -> GatewayState:
        if self.stopping:
            return GatewayState.STOPPING
        return GatewayState.FAULT if any(a.state == AxisState.FAULT for a in self.axes.values()) else GatewayState.RUNNING

    # ------------------------------------------------------------------ core
    def on_tick(self, t: float) -> list[can.Message]:
        records = self.records
        if records is not None and self.cycles:
            self._note_cycle(records)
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
            a.new_cycle(t)
        out.append(Sync(self.cycles % SYNC_COUNTER_SPAN))
        self.cycle_t = t
        self._cycle_references = {}
        self.cycles += 1
        if t >= self._next_heartbeat or self.setpoint_session != self._announced_session:  # a new session at once
            out.append(GatewayHeartbeat(NmtState.OPERATIONAL, self.state, self.setpoint_session))
            self._announced_session = self.setpoint_session
            self._next_heartbeat = t + self.cfg.heartbeat_period
        return self._send(out, t)

    def after_tick(self) -> None:
        """Call once the tick's frames are out: each enabled axis' controller does the part of its
        work that needs only this cycle's reference (Axis.prepare), so that the drives' feedback is
        answered with less work between the frame in and the command out."""
        for a in self.axes.values():
            if a.state == AxisState.ENABLED:
                a.prepare(self._reference(a), self.cycle_t, self.period)

    def _note_cycle(self, records: list) -> None:
        """What the last cycle was asked (gateway.protocol.recording), stamped with its time."""
        state = getattr(self.references, "state", None)
        enabled = {a.node for a in self.axes.values() if a.state == AxisState.ENABLED}
        frames = [machine_frame(getattr(state, "value", None), enabled, self.cycles - 1)]
        for a in self.axes.values():
            frames += reference_frames(a.node, a.reference.position, a.reference.velocity, a.reference.acceleration)
        records.append((self.cycle_t, frames))

    def _send(self, msgs: list, t: float) -> list[can.Message]:
        return self.port.send(self.link.outgoing(msgs), t)

    def _another_master(self, frame: can.Message, msg) -> None:
        self.foreign_master_frames += 1
        what = "SYNC" if isinstance(msg, Sync) else f"COMMAND to node {msg.node}"
        self.last_foreign_master = f"{what} (ID 0x{frame.arbitration_id:03X}) that this gateway did not send"
        self.fault_all(f"another master on the bus: {self.last_foreign_master}")

    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]:
        msg = self.port.receive(frame)
        if msg is None:
            return []
        out: list[can.Message] = []
        for m in self.link.incoming(msg, t):
            out += self._take(m, frame, t)
        return out

    def _take(self, msg, frame: can.Message, t: float) -> list[can.Message]:
        if isinstance(msg, LinkFault):
            self.by_node[msg.node].fault(msg.reason)
            return []
        if isinstance(msg, (DriveFeedback, LoadFeedback)):
            a = self.by_node[msg.node]
            if isinstance(msg, DriveFeedback):
                a.on_feedback(msg, t)
            else:
                a.on_load_feedback(msg, t)
            return self._send([self._command(a)], t) if a.ready else []
        if isinstance(msg, Emergency):
            self.by_node[msg.node].on_emergency(msg, t)
        elif isinstance(msg, Heartbeat):
            self.drive_heartbeats[msg.node] = msg.state
        elif isinstance(msg, AxisSetpoint) and self.on_setpoint is not None:
            self.on_setpoint(self.by_node[msg.node].name, msg, t)
        elif isinstance(msg, (Sync, TorqueCommand)):
            self._another_master(frame, msg)
        return []

    def _reference(self, a: Axis) -> Reference:
        """The axis' reference for the cycle under way, asked of the source once a cycle (the same
        object for its preparation and its command, also a command sent late, at the next tick)."""
        ref = self._cycle_references.get(a.name)
        if ref is None:
            ref = self._cycle_references[a.name] = self.references.reference(a.name, self.cycle_t)
        return ref

    def _command(self, a: Axis):
        return a.control(self._reference(a), self.cycle_t, self.period)
