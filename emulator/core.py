"""EmulatorCore: every drive on one bus, behind the protocol. Sans-I/O.

on_frame(frame, t) and on_tick(t) return the frames the drives put on the bus: FEEDBACK (and
LOAD_FEEDBACK) in answer to SYNC, EMCY on faults, heartbeats. Physics is integrated on a fixed
grid of 1/physics_hz, so it always runs finer than the bus cycle, up to the time of each call that
needs it: a SYNC (the drives sample), a change of a drive's state, or a tick with the physics a
cycle behind. A COMMAND that only queues a torque reference (it acts at its own time, within the
steps) and a tick that changes nothing leave it to the next. Whoever reads the plant between calls
steps it first (advance_to).
"""

from __future__ import annotations

import can

from gateway.config import MachineConfig
from gateway.protocol import Codec, ErrorCode, Heartbeat, NmtState, Sync, TorqueCommand
from gateway.protocol.port import Port
from gateway.fieldbus.codec import codec_for
from emulator.cia402_drive import Cia402Drive
from emulator.drive import DriveModel
from emulator.odrive_drive import OdriveDrive
from gateway.protocol.cia402 import CanopenSync, Cia402Command, MasterHeartbeat, NmtControl, SdoRequest


class EmulatorCore:
    # the drives live in physical time: a real-time runner hands each frame over at the time it was
    # on the bus (its receive timestamp), so a held-up host delays the answers, not the physics
    bus_time = True

    def __init__(self, cfg: MachineConfig, codec: Codec | None = None):
        self.cfg = cfg
        self.codec = codec or codec_for(cfg)
        self.drives = {ax.node: DriveModel(name, ax) for name, ax in cfg.axes.items()}
        self.by_name = {d.name: d for d in self.drives.values()}
        self.h = 1.0 / cfg.physics_hz
        self._steps = 0  # physics steps taken; time = steps * h
        # SYNCs answered with the state of a later moment than theirs, by more than a quarter cycle:
        # the physics had run past them (a runner that ticked before taking the SYNCs waiting)
        self.late_samples = 0
        self._late_by = 0.25 / cfg.cycle_hz
        self._next_heartbeat = {n: 0.0 for n in self.drives}
        self.port = Port(self.codec)
        profiles = {ax.drive.profile for ax in cfg.axes.values()}
        # the CANopen face of each drive on the CiA 402 profile (None: the native protocol)
        self.canopen = ({n: Cia402Drive(d, d.cfg.drive.eds) for n, d in self.drives.items()}
                        if profiles == {"cia402"} else None)
        # the CANSimple face of each drive on the ODrive profile (None: another protocol)
        self.odrive = {n: OdriveDrive(d) for n, d in self.drives.items()} if profiles == {"odrive"} else None
        self._native = self.canopen is None and self.odrive is None  # the native protocol's drives
        periods = [o.estimate_period for o in (self.odrive or {}).values() if o.estimate_period]
        self.tick_period = min([1.0 / cfg.cycle_hz] + periods)  # a drive with its own rate ticks at it
        for d in self.drives.values():  # compile the physics now (or load it from numba's cache), not in the first cycle
            d.advance(0, 0, self.h)

    @property
    def t(self) -> float:
        return self._steps * self.h

    def advance_to(self, t: float) -> None:
        target = int(t / self.h + 1e-9)
        n = target - self._steps
        if n <= 0:
            return
        for d in self.drives.values():  # the drives' mechanics are independent of each other
            d.advance(self._steps, n, self.h)
        self._steps = target

    def on_frame(self, frame: can.Message, t: float) -> list[can.Message]:
        msg = self.port.receive(frame)
        if not self._only_queues(msg):
            self.advance_to(t)
        out: list = []
        if self.odrive is not None:
            node = getattr(msg, "node", None)
            if node in self.odrive:
                out.extend(self.odrive[node].on_message(msg, t))
        elif self.canopen is not None:
            if isinstance(msg, CanopenSync):
                self._sampled(t)
                for c in self.canopen.values():
                    out.extend(c.on_sync(t))
            elif isinstance(msg, Cia402Command):
                self.canopen[msg.node].on_rpdo(msg, t)
            elif isinstance(msg, NmtControl):
                for c in self.canopen.values():
                    out.extend(c.on_nmt(msg))
            elif isinstance(msg, MasterHeartbeat):
                for c in self.canopen.values():
                    c.on_master_heartbeat(t)
            elif isinstance(msg, SdoRequest):
                out.extend(self.canopen[msg.node].on_sdo(msg.payload))
        elif isinstance(msg, Sync):
            self._sampled(t)
            for d in self.drives.values():
                out.extend(d.feedback(t))
        elif isinstance(msg, TorqueCommand):
            out.extend(self.drives[msg.node].on_command(msg, t))
        return self.port.send(out, t)

    def _only_queues(self, msg) -> bool:
        """A native COMMAND that only queues its drive's torque reference, at its own time: the
        physics that reference acts on is stepped when it is next needed (the next SYNC's sample, or
        a tick), and steps exactly as it would have from here."""
        if not self._native or not isinstance(msg, TorqueCommand):
            return False
        drive = self.drives.get(msg.node)
        return drive is not None and drive.only_queues(msg)

    def _sampled(self, t: float) -> None:
        """The drives sample at a SYNC of time `t`: count it if their physics had run past it."""
        if self.t > t + self._late_by:
            self.late_samples += 1

    def on_tick(self, t: float) -> list[can.Message]:
        if self._tick_needs_physics(t):
            self.advance_to(t)
        out: list = []
        for node, d in self.drives.items():
            emergencies = d.check_watchdog(t)
            period = d.cfg.drive.heartbeat_period
            if self.odrive is not None:  # no EMCY on CANSimple: the heartbeat's axis error says it
                o = self.odrive[node]
                out.extend(o.on_tick(t))
                if t >= self._next_heartbeat[node]:
                    out.append(o.heartbeat())
                    self._next_heartbeat[node] = t + period
                continue
            out.extend(emergencies)
            if self.canopen is not None:
                c = self.canopen[node]
                c.follow_drive()  # a watchdog's fault shows in the statusword at once
                out.extend(c.check_master(t))
                period = c.heartbeat_period(period)
            if t >= self._next_heartbeat[node]:
                out.append(self.canopen[node].heartbeat() if self.canopen is not None
                           else Heartbeat(node, NmtState.OPERATIONAL))
                self._next_heartbeat[node] = t + period
        return self.port.send(out, t)

    def _tick_needs_physics(self, t: float) -> bool:
        """A tick steps the physics to its time where a drive's state may change in it (a command
        watchdog trips; the CiA 402 and ODrive faces read and follow the drive), or where the physics
        stands a cycle or more behind (no SYNC came to step it). Otherwise the next SYNC steps it, in
        one call of the kernel instead of two, to the same state."""
        if not self._native or t - self.t >= self.tick_period:
            return True
        return any(d.watchdog_expired(t) for d in self.drives.values())

    def start_enabled(self, axis: str, torque: float, t: float) -> None:
        """Begin a run with this drive already enabled, holding this torque (a run that starts in
        steady state); a CiA 402 drive also operational and in operation enabled, an ODrive in
        closed loop control."""
        self.by_name[axis].start_enabled(torque, t)
        node = self.by_name[axis].node
        if self.canopen is not None:
            self.canopen[node].start_operation_enabled()
        if self.odrive is not None:
            self.odrive[node].start_closed_loop(torque)

    def inject_fault(self, axis: str, code: ErrorCode, t: float) -> list[can.Message]:
        """Latch a fault in one drive now; returns the EMCY frame it sends (an ODrive sends none: its
        heartbeat's axis error says it)."""
        self.advance_to(t)
        drive = self.by_name[axis]
        emergencies = drive.inject_fault(code)
        if self.odrive is not None:
            self.odrive[drive.node].follow_drive()
            return []
        if self.canopen is not None:
            self.canopen[drive.node].follow_drive()
        return self.port.send(emergencies, t)
