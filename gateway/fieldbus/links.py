"""Between the axes and a drive profile's frames: the axes speak one set of messages (FEEDBACK,
LOAD_FEEDBACK, COMMAND, SYNC, the heartbeat); a link turns a profile's messages into those and
back. Sans-I/O. The native profile's link passes everything through.

The CiA 402 link (cyclic synchronous torque):
- TPDO1 (statusword, position) and TPDO2 (velocity, load encoder) answering one SYNC make one
  FEEDBACK (and LOAD_FEEDBACK where the axis has a load encoder). The drive sends no alive
  counter: the counter given to its feedback is that of the SYNC it answers, so a TPDO missing
  for a cycle is an alive gap and one repeated within a cycle is stale, as on the native
  protocol.
- The statusword's state becomes the axis' drive state (operation enabled: Enabled; fault and
  fault reaction: Fault; any other: Disabled), bit 11 (internal limit) the torque saturation.
- A COMMAND becomes RPDO1: the controlword that walks the drive towards what the axis asks
  (shutdown → switch on → enable operation; Enable=0: shutdown; a fault reset: bit 7's rising
  edge) and the target torque, zero unless the drive is in operation enabled.
- SYNC carries the CANopen counter (1..240), the gateway's heartbeat the NMT state alone, and
  the first cycle is preceded by NMT start to every node.
"""

from __future__ import annotations

from dataclasses import dataclass

from gateway.protocol import DriveFeedback, DriveState, GatewayHeartbeat, LoadFeedback, Sync, TorqueCommand
from gateway.protocol.native import SYNC_COUNTER_SPAN
from gateway.protocol.cia402 import (
    SYNC_OVERFLOW, CanopenSync, Cia402Command, Cia402Motion, Cia402Status, MasterHeartbeat, NmtCommand, NmtControl,
)
from gateway.protocol.cia402 import states as s402
from gateway.protocol.odrive import (
    SUPPORTED_FIRMWARE, AxisState, ClearErrors, ControlMode, EncoderEstimates, InputMode, OdriveHeartbeat,
    SetAxisState, SetControllerMode, SetInputTorque, Torques, Version, VersionRequest, error_words,
)
from gateway.fieldbus.command_path import CommandPathCheck


class NativeLink:
    command_kind = "COMMAND"
    quick_stop = False  # an e-stop: native drives take Enable=0, which already cuts at once

    def incoming(self, msg, t: float) -> list:
        return [msg]

    def outgoing(self, msgs: list) -> list:
        return msgs

    def sync_messages(self) -> list:
        """The SYNCs this link sends, one a cycle, in the order they repeat (kernel_sync.py)."""
        return [Sync(k) for k in range(SYNC_COUNTER_SPAN)]

    def start_enabled(self, node: int) -> None:
        """A run that starts with this drive enabled: nothing to note, its feedback says its state."""


_DRIVE_STATE = {s402.Cia402State.OPERATION_ENABLED: DriveState.ENABLED, s402.Cia402State.FAULT: DriveState.FAULT,
                s402.Cia402State.FAULT_REACTION_ACTIVE: DriveState.FAULT}


class Cia402Link:
    command_kind = "RPDO1"
    quick_stop = False  # an e-stop: the controlword's quick stop, until a reset

    def __init__(self, load_encoders: dict[int, bool]):
        self.load_encoders = load_encoders  # node -> has a load encoder
        self.states: dict[int, s402.Cia402State | None] = {n: None for n in load_encoders}
        self._status: dict[int, tuple[int, int, float]] = {}  # node -> (sync, statusword, position) this cycle
        self.sync = 0  # the alive counter of the last SYNC sent (its lashgate count, mod 256)
        self.cycles = 0
        self.started = False

    def start_enabled(self, node: int) -> None:
        """A run that starts with this drive enabled: nothing to note, each TPDO1's statusword says."""

    # ---------------------------------------------------------------- frames in
    def incoming(self, msg, t: float) -> list:
        if isinstance(msg, Cia402Status):
            self.states[msg.node] = s402.state_of(msg.statusword)
            self._status[msg.node] = (self.sync, msg.statusword, msg.position)
            return []
        if isinstance(msg, Cia402Motion):
            status = self._status.pop(msg.node, None)
            if status is None:  # no TPDO1 this cycle: no feedback (the watchdogs decide)
                return []
            sync, word, position = status
            state = self.states[msg.node]  # the state of that TPDO1's statusword
            out = [DriveFeedback(msg.node, position, msg.velocity, _DRIVE_STATE.get(state, DriveState.DISABLED),
                                 bool(word & s402.INTERNAL_LIMIT), False, sync)]
            if self.load_encoders.get(msg.node):
                out.append(LoadFeedback(msg.node, msg.load_position, sync))
            return out
        if isinstance(msg, CanopenSync):  # only ever someone else's (or our echo): the master check
            return [Sync(msg.counter)]
        if isinstance(msg, Cia402Command):
            return [TorqueCommand(msg.node, msg.torque, False, False, msg.controlword & 0xFF)]
        return [msg]

    # --------------------------------------------------------------- frames out
    def outgoing(self, msgs: list) -> list:
        out: list = []
        for m in msgs:
            if isinstance(m, Sync):
                if not self.started:
                    out.append(NmtControl(NmtCommand.START, 0))
                    self.started = True
                self.sync = m.counter
                out.append(self._canopen_sync(self.cycles))
                self.cycles += 1
            elif isinstance(m, TorqueCommand):
                state = self.states.get(m.node)
                word = s402.controlword_for(state, m.enable, m.fault_reset, self.quick_stop)
                torque = m.torque if m.enable and state is s402.Cia402State.OPERATION_ENABLED else 0.0
                out.append(Cia402Command(m.node, word, torque))
            elif isinstance(m, GatewayHeartbeat):
                out.append(MasterHeartbeat(m.nmt_state))
            else:
                out.append(m)
        return out

    @staticmethod
    def _canopen_sync(cycle: int) -> CanopenSync:
        return CanopenSync(cycle % SYNC_OVERFLOW + 1)

    def sync_messages(self) -> list:
        """The SYNCs this link sends, one a cycle, in the order they repeat (counter 1..240)."""
        return [self._canopen_sync(k) for k in range(SYNC_OVERFLOW)]


@dataclass
class LinkFault:
    """A drive the link cannot use (e.g. a firmware it does not support): its axis faults."""

    node: int
    reason: str


_ODRIVE_STATE_RESEND = 10  # cycles between repeats of a state request the drive has not yet followed


class OdriveLink:
    """ODrive CANSimple (0.6.x). No SYNC: each encoder estimate is a FEEDBACK, counted by the
    link (the drive sends no counter; the axes measure steps by their arrival times), with the
    state of the drive's last heartbeat (closed loop control: Enabled; an error: Fault; any other:
    Disabled). A COMMAND becomes Set_Input_Torque every cycle (it feeds the drive's watchdog),
    and a Set_Axis_State when the drive is not yet where the axis wants it; a fault reset is
    Clear_Errors. Before the first cycle: Get_Version (a firmware other than 0.6.x faults its axis
    with the version in the reason) and Set_Controller_Mode (torque control, passthrough).
    The drive's Get_Torques reports prove the command path (gateway.fieldbus.command_path): a
    drive that stops reporting, or follows a torque the gateway did not command, faults its axis."""

    command_kind = "SET_INPUT_TORQUE"
    quick_stop = False  # an e-stop: idle and zero torque, as for Enable=0

    def __init__(self, nodes: list[int], report_periods: dict[int, float] | None = None, cycle: float = 0.002):
        self.nodes = nodes
        self.paths = {n: CommandPathCheck((report_periods or {}).get(n, 0.01), cycle) for n in nodes}
        self._now = 0.0  # the time of the last frame in: commands go out right after the estimates
        self.heartbeats: dict[int, OdriveHeartbeat] = {}
        self.versions: dict[int, str] = {}
        self._counts = {n: 0 for n in nodes}
        self._requested: dict[int, tuple[AxisState, int]] = {}  # node -> (state asked, cycles since)
        self.started = False

    def state(self, node: int) -> DriveState:
        hb = self.heartbeats.get(node)
        if hb is None:
            return DriveState.DISABLED
        if hb.axis_error:
            return DriveState.FAULT
        return DriveState.ENABLED if hb.axis_state == AxisState.CLOSED_LOOP_CONTROL else DriveState.DISABLED

    def start_enabled(self, node: int) -> None:
        """A run that starts with this drive in closed loop control: it is taken as Enabled until its
        first heartbeat says otherwise (its estimates come before that heartbeat)."""
        self.heartbeats[node] = OdriveHeartbeat(node, 0, AxisState.CLOSED_LOOP_CONTROL, 0, True)

    def incoming(self, msg, t: float) -> list:
        self._now = t
        if isinstance(msg, EncoderEstimates):
            count = self._counts[msg.node] = (self._counts[msg.node] + 1) % 256
            out = [DriveFeedback(msg.node, msg.position, msg.velocity, self.state(msg.node), False, False, count)]
            broken = self.paths[msg.node].silent(t)
            return [LinkFault(msg.node, broken)] + out if broken else out  # the fault first: no torque after it
        if isinstance(msg, Torques):
            broken = self.paths[msg.node].reported(t, msg.target)
            return [LinkFault(msg.node, broken)] if broken else []
        if isinstance(msg, OdriveHeartbeat):
            before = self.heartbeats.get(msg.node)
            self.heartbeats[msg.node] = msg
            self.paths[msg.node].armed(t, msg.axis_state == AxisState.CLOSED_LOOP_CONTROL and not msg.axis_error)
            if msg.axis_error and (before is None or not before.axis_error):
                return [LinkFault(msg.node, f"ODrive error 0x{msg.axis_error:08X} ({error_words(msg.axis_error)})")]
            return []
        if isinstance(msg, Version):
            version = f"{msg.fw_major}.{msg.fw_minor}.{msg.fw_revision}"
            self.versions[msg.node] = version
            if (msg.fw_major, msg.fw_minor) != SUPPORTED_FIRMWARE:
                return [LinkFault(msg.node, f"ODrive firmware {version} is not supported (lashgate speaks "
                                            f"{SUPPORTED_FIRMWARE[0]}.{SUPPORTED_FIRMWARE[1]}.x CANSimple)")]
            return []
        if isinstance(msg, SetInputTorque):  # someone else's (or our echo): the master check
            return [TorqueCommand(msg.node, msg.torque, False, False, 0)]
        return []

    def sync_messages(self) -> list:
        """None: CANSimple has no SYNC (each drive reports at its own rate)."""
        return []

    def outgoing(self, msgs: list) -> list:
        out: list = []
        for m in msgs:
            if isinstance(m, Sync):
                if not self.started:
                    self.started = True
                    for n in self.nodes:
                        out += [VersionRequest(n), SetControllerMode(n, ControlMode.TORQUE_CONTROL, InputMode.PASSTHROUGH)]
            elif isinstance(m, TorqueCommand):
                out += self._command(m)
        return out

    def _command(self, m: TorqueCommand) -> list:
        out: list = []
        state = self.state(m.node)
        if m.fault_reset:
            out.append(ClearErrors(m.node, 0))
            self.paths[m.node].reset()
        want = AxisState.CLOSED_LOOP_CONTROL if m.enable and state != DriveState.FAULT else AxisState.IDLE
        hb = self.heartbeats.get(m.node)
        now = hb.axis_state if hb is not None else None
        asked, since = self._requested.get(m.node, (None, 0))
        if now != want and (asked != want or since >= _ODRIVE_STATE_RESEND):
            out.append(SetAxisState(m.node, want))
            self._requested[m.node] = (want, 0)
        else:
            self._requested[m.node] = (asked, since + 1)
        torque = m.torque if m.enable and state == DriveState.ENABLED else 0.0
        self.paths[m.node].commanded(self._now, torque)
        out.append(SetInputTorque(m.node, torque))
        return out


def link_for(cfg):
    names = {ax.drive.profile for ax in cfg.axes.values()}
    if names == {"cia402"}:
        return Cia402Link({ax.node: ax.encoder.has_load_encoder for ax in cfg.axes.values()})
    if names == {"odrive"}:
        return OdriveLink([ax.node for ax in cfg.axes.values()],
                          {ax.node: 1.0 / ax.drive.torques_rate for ax in cfg.axes.values()}, 1.0 / cfg.cycle_hz)
    return NativeLink()
