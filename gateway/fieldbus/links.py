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

from gateway.protocol import DriveFeedback, DriveState, GatewayHeartbeat, LoadFeedback, Sync, TorqueCommand
from gateway.protocol.cia402 import (
    SYNC_OVERFLOW, CanopenSync, Cia402Command, Cia402Motion, Cia402Status, MasterHeartbeat, NmtCommand, NmtControl,
)
from gateway.protocol.cia402 import states as s402


class NativeLink:
    command_kind = "COMMAND"

    def incoming(self, msg, t: float) -> list:
        return [msg]

    def outgoing(self, msgs: list) -> list:
        return msgs


_DRIVE_STATE = {s402.Cia402State.OPERATION_ENABLED: DriveState.ENABLED, s402.Cia402State.FAULT: DriveState.FAULT,
                s402.Cia402State.FAULT_REACTION_ACTIVE: DriveState.FAULT}


class Cia402Link:
    command_kind = "RPDO1"

    def __init__(self, load_encoders: dict[int, bool]):
        self.load_encoders = load_encoders  # node -> has a load encoder
        self.states: dict[int, s402.Cia402State | None] = {n: None for n in load_encoders}
        self._status: dict[int, tuple[int, int, float]] = {}  # node -> (sync, statusword, position) this cycle
        self.sync = 0  # the alive counter of the last SYNC sent (its lashgate count, mod 256)
        self.cycles = 0
        self.started = False

    def drive_state(self, node: int) -> s402.Cia402State | None:
        return self.states.get(node)

    # ---------------------------------------------------------------- frames in
    def incoming(self, msg, t: float) -> list:
        if isinstance(msg, Cia402Status):
            self._status[msg.node] = (self.sync, msg.statusword, msg.position)
            self.states[msg.node] = s402.state_of(msg.statusword)
            return []
        if isinstance(msg, Cia402Motion):
            status = self._status.pop(msg.node, None)
            if status is None:  # no TPDO1 this cycle: no feedback (the watchdogs decide)
                return []
            sync, word, position = status
            state = s402.state_of(word)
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
                out.append(CanopenSync(self.cycles % SYNC_OVERFLOW + 1))
                self.cycles += 1
            elif isinstance(m, TorqueCommand):
                state = self.states.get(m.node)
                word = s402.controlword_for(state, m.enable, m.fault_reset)
                torque = m.torque if m.enable and state is s402.Cia402State.OPERATION_ENABLED else 0.0
                out.append(Cia402Command(m.node, word, torque))
            elif isinstance(m, GatewayHeartbeat):
                out.append(MasterHeartbeat(m.nmt_state))
            else:
                out.append(m)
        return out


def link_for(cfg):
    names = {ax.drive.profile for ax in cfg.axes.values()}
    if names == {"cia402"}:
        return Cia402Link({ax.node: ax.encoder.load_counts_per_rev > 0 for ax in cfg.axes.values()})
    return NativeLink()
