"""An emulated CiA 402 drive in cyclic synchronous torque mode, on the same mechanics. Sans-I/O.

It speaks lashgate's CiA 402 mapping (gateway.protocol.cia402): NMT (boots pre-operational, PDOs
only once started), the 402 state machine driven by the controlword, RPDOs taken at the next
SYNC (a cycle of delay, as on a real drive), TPDO1 and TPDO2 answering every SYNC, EMCYs and its
heartbeat. The power stage, torque loop, watchdog, brake and mechanics are the native drive's
(emulator.drive.DriveModel).
"""

from __future__ import annotations

from gateway.protocol import DriveState, Heartbeat, NmtState
from gateway.protocol.cia402 import Cia402Command, Cia402Motion, Cia402Status, NmtCommand, NmtControl
from gateway.protocol.cia402 import states as s402
from emulator.drive import DriveModel


class Cia402Drive:
    """The CANopen face of one DriveModel."""

    def __init__(self, drive: DriveModel):
        self.drive = drive
        self.node = drive.node
        self.nmt = NmtState.PRE_OPERATIONAL
        self.state = s402.Cia402State.SWITCH_ON_DISABLED
        self._controlword = 0  # the controlword in effect (taken at the last SYNC)
        self._received: tuple[int, float] | None = None  # the RPDO waiting for the next SYNC
        self.booted = False

    def start_operation_enabled(self) -> None:
        """Operational and in operation enabled from the start (a run that begins in steady state)."""
        self.nmt, self.booted = NmtState.OPERATIONAL, True
        self.state = s402.Cia402State.OPERATION_ENABLED
        self._controlword = s402.Command.ENABLE_OPERATION.value

    def on_nmt(self, msg: NmtControl) -> list:
        if msg.target not in (0, self.node):
            return []
        if msg.command == NmtCommand.START:
            self.nmt = NmtState.OPERATIONAL
        elif msg.command == NmtCommand.STOP:
            self.nmt = NmtState.STOPPED
            self.drive.power_off()
        elif msg.command == NmtCommand.ENTER_PRE_OPERATIONAL:
            self.nmt = NmtState.PRE_OPERATIONAL
        else:  # a reset: boots again, pre-operational, power off
            self.drive.power_off()
            self.nmt, self.booted = NmtState.PRE_OPERATIONAL, False
            return [Heartbeat(self.node, NmtState.BOOT_UP)]
        return []

    def on_rpdo(self, msg: Cia402Command, t: float) -> None:
        if self.nmt == NmtState.OPERATIONAL:
            self._received = (msg.controlword, msg.torque)
            self.drive.commanded(t)

    def on_sync(self, t: float) -> list:
        """Take the RPDO received since the last SYNC, then answer with TPDO1 and TPDO2."""
        if self.nmt != NmtState.OPERATIONAL:
            return []
        out: list = []
        d = self.drive
        self.follow_drive()
        if self._received is not None:
            controlword, torque = self._received
            self._received = None
            before = self.state
            self.state = s402.after(self.state, controlword, self._controlword)
            self._controlword = controlword
            if before is s402.Cia402State.FAULT and self.state is not before:
                out += d.reset_fault()
            if self.state in s402.POWERED and before not in s402.POWERED:
                out += d.power_on()
            elif self.state not in s402.POWERED and before in s402.POWERED:
                d.power_off()
            if self.state is s402.Cia402State.OPERATION_ENABLED:
                out += d.command_torque(t, torque)
            elif self.state is s402.Cia402State.QUICK_STOP_ACTIVE:
                out += d.command_torque(t, 0.0)  # torque mode's quick stop: torque to zero
            self.follow_drive()
        fb = d.feedback(t)
        motor = fb[0]
        load = fb[1].position if len(fb) > 1 else 0.0
        word = s402.statusword(self.state, limit=motor.torque_saturated)
        out += [Cia402Status(self.node, word, motor.position), Cia402Motion(self.node, motor.velocity, load)]
        return out

    def follow_drive(self) -> None:
        """The power stage's own changes: a fault (watchdog, injected), or STO refusing to enable."""
        d = self.drive
        if d.state == DriveState.FAULT:
            self.state = s402.Cia402State.FAULT
        elif d.state == DriveState.DISABLED and self.state in s402.POWERED:
            self.state = s402.Cia402State.SWITCH_ON_DISABLED

    def heartbeat(self) -> Heartbeat:
        if not self.booted:
            self.booted = True
            return Heartbeat(self.node, NmtState.BOOT_UP)
        return Heartbeat(self.node, self.nmt)
