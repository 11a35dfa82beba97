"""An emulated CiA 402 drive in cyclic synchronous torque mode, on the same mechanics. Sans-I/O.

It speaks lashgate's CiA 402 mapping (gateway.protocol.cia402): NMT (boots pre-operational, PDOs
only once started), the 402 state machine driven by the controlword, RPDOs taken at the next
SYNC (a cycle of delay, as on a real drive), TPDO1 and TPDO2 answering every SYNC, EMCYs and its
heartbeat. The power stage, torque loop, watchdog, brake and mechanics are the native drive's
(emulator.drive.DriveModel).
"""

from __future__ import annotations

from pathlib import Path

from gateway.protocol import DriveState, ErrorCode, Heartbeat, NmtState
from gateway.protocol.cia402 import Cia402Command, Cia402Motion, Cia402Status, NmtCommand, NmtControl, SdoResponse
from gateway.protocol.cia402 import states as s402
from emulator.drive import DriveModel
from emulator.sdo_server import SdoServer, load_dictionary
from gateway.commissioning.objects import entry_value, mapping_for

EMULATED_EDS = Path(__file__).with_name("eds") / "lashgate-cst-drive.eds"
CST = 10  # modes of operation: cyclic synchronous torque
CANNOT_MAP, VALUE_RANGE = 0x06040041, 0x06090030
MAPPINGS = (0x1600, 0x1A00, 0x1A01)  # the PDO mappings this drive can take: lashgate's


def _lashgate_entries() -> dict[tuple[int, int], set[int]]:
    """(mapping, sub) -> the entries lashgate writes there, for a drive with a load encoder and without."""
    out: dict[tuple[int, int], set[int]] = {}
    for has_load_encoder in (True, False):
        for mapping, entries in mapping_for(has_load_encoder).items():
            for k, entry in enumerate(entries, start=1):
                out.setdefault((mapping, k), set()).add(entry_value(*entry))
    return out


LASHGATE_ENTRIES = _lashgate_entries()


class Cia402Drive:
    """The CANopen face of one DriveModel."""

    def __init__(self, drive: DriveModel, eds: str | Path | None = None):
        self.drive = drive
        self.node = drive.node
        self.sdo = SdoServer(load_dictionary(str(eds or EMULATED_EDS), drive.node), self._live, self._check)
        self._last_motion = (0.0, 0.0, 0.0)  # the last TPDOs' position, velocity, load (SI, at the output)
        self._master_seen: float | None = None  # when the gateway's heartbeat last came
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

    # ----------------------------------------------------------------- SDO
    def on_sdo(self, payload: int) -> list:
        reply = self.sdo.on_request(payload.to_bytes(8, "little"))
        return [SdoResponse(self.node, int.from_bytes(reply, "little"))] if reply else []

    def _live(self, index: int, sub: int):
        if index == 0x6041:
            return s402.statusword(self.state)
        if index == 0x6061:
            return self.sdo.value(0x6060) if self.cst_supported else 0
        position, velocity, load = self._last_motion  # in the counts the TPDOs carry
        if index == 0x6064:
            return round(position / self.drive.motor_encoder.q)
        if index == 0x606C:
            return round(velocity / self.drive.motor_encoder.q)
        if index == 0x60E4 and sub == 1:
            return round(load / self.drive.load_encoder.q) if self.drive.load_encoder is not None else 0
        if index == 0x1001:
            return 0x01 if self.state in s402.FAULTED else 0
        return None

    @property
    def cst_supported(self) -> bool:
        return bool(self.sdo.value(0x6502) & (1 << 9))

    def _check(self, index: int, sub: int, value) -> int | None:
        if index == 0x6060 and value == CST and not self.cst_supported:
            return VALUE_RANGE
        if index == 0x6060 and value != CST:
            return VALUE_RANGE  # the only mode it has
        if index in MAPPINGS:
            default = self.sdo.variable(index, sub).default
            if sub == 0 and value not in (0, default):
                return CANNOT_MAP
            if sub > 0 and value not in (0, default, *LASHGATE_ENTRIES.get((index, sub), ())):
                return CANNOT_MAP  # it speaks only lashgate's mapping (with a load encoder or without)
        return None

    @property
    def torque_mode(self) -> bool:
        """In cyclic synchronous torque: the target torque is followed."""
        return self.cst_supported and self.sdo.value(0x6060) == CST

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
                out += d.command_torque(t, torque if self.torque_mode else 0.0)
            elif self.state is s402.Cia402State.QUICK_STOP_ACTIVE:
                # CST's quick stop: zero torque at once, then (0x605A = 2) power off, switch on disabled
                d.command_torque(t, 0.0)
                d.power_off()
                self.state = s402.Cia402State.SWITCH_ON_DISABLED
            self.follow_drive()
        fb = d.feedback(t)
        motor = fb[0]
        load = fb[1].position if len(fb) > 1 else 0.0
        self._last_motion = (motor.position, motor.velocity, load)  # for an SDO read of the same objects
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

    # ------------------------------------------------------------ heartbeats
    def on_master_heartbeat(self, t: float) -> None:
        self._master_seen = t

    def check_master(self, t: float) -> list:
        """The heartbeat consumer (0x1016.1: the gateway's node and a time in ms): a gateway whose
        heartbeat stops for that long faults a powered drive (EMCY 0x8130, the fault reaction)."""
        entry = int(self.sdo.value(0x1016, 1))
        limit = (entry & 0xFFFF) * 1e-3
        if not limit or self._master_seen is None or self.nmt != NmtState.OPERATIONAL:
            return []
        if t - self._master_seen > limit + 1e-9 and self.drive.state == DriveState.ENABLED:
            out = self.drive.inject_fault(ErrorCode.COMMAND_TIMEOUT)  # 0x8130: life guard or heartbeat error
            self.follow_drive()
            return out
        return []

    def heartbeat_period(self, configured: float) -> float:
        """The producer heartbeat time 0x1017 (ms), or the configuration's when it is 0."""
        ms = int(self.sdo.value(0x1017))
        return ms * 1e-3 if ms > 0 else configured

    def heartbeat(self) -> Heartbeat:
        if not self.booted:
            self.booted = True
            return Heartbeat(self.node, NmtState.BOOT_UP)
        return Heartbeat(self.node, self.nmt)
