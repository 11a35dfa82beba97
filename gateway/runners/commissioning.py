"""Find, inspect, check and configure the CiA 402 drives of a machine over SDO and NMT.

The I/O of commissioning: blocking and off the cyclic path, it runs before a session starts, on
a canopen Network. What a drive's answers mean is judged in gateway.commissioning.checks. Every
refusal names the drive (axis and node) and the object, and decodes SDO abort codes to words.
"""

from __future__ import annotations

import time
from contextlib import contextmanager

import can
import canopen
from canopen.sdo import SdoArray, SdoRecord
from canopen.sdo.exceptions import SdoAbortedError, SdoCommunicationError

from gateway.commissioning.checks import CommissioningError, DriveReport, judge, load_eds
from gateway.commissioning.objects import COMMUNICATION, CST, entry_value, mapping_for
from gateway.config import MachineConfig


class Commissioner:
    def __init__(self, network: canopen.Network, cfg: MachineConfig, timeout: float = 1.0):
        self.network, self.cfg, self.timeout = network, cfg, timeout
        self.nodes = {}
        for name, ax in cfg.axes.items():
            node = network.add_node(ax.node, load_eds(name, ax))
            node.sdo.RESPONSE_TIMEOUT = timeout
            self.nodes[name] = node

    # ------------------------------------------------------------------ access
    def _variable(self, name: str, index: int, sub: int):
        obj = self.nodes[name].sdo[index]
        return obj[sub] if isinstance(obj, (SdoRecord, SdoArray)) else obj

    def _read(self, name: str, index: int, sub: int = 0):
        return self._sdo(name, "read", index, sub, lambda var: var.raw)

    def _write(self, name: str, index: int, sub: int, value) -> None:
        def write(var):
            var.raw = value
        self._sdo(name, f"write of {value!r} to", index, sub, write)

    def _sdo(self, name: str, what: str, index: int, sub: int, action):
        """One SDO transfer on an object, its failures told in words naming the drive and the object."""
        node = self.nodes[name]
        where = f"axis {name} (node {node.id})"
        try:
            return action(self._variable(name, index, sub))
        except KeyError:
            raise CommissioningError(f"{where}: its EDS has no object 0x{index:04X}.{sub}") from None
        except SdoAbortedError as exc:
            raise CommissioningError(f"{where}: the SDO {what} 0x{index:04X}.{sub} was refused: {exc}") from None
        except SdoCommunicationError:
            raise CommissioningError(f"{where}: no answer to an SDO {what} 0x{index:04X}.{sub} within "
                                     f"{self.timeout:g} s (is the drive on the bus with node ID {node.id}?)") from None

    # ---------------------------------------------------------------- the jobs
    def wait_for(self, name: str, wait: float) -> None:
        """Until the drive answers an SDO read of its device type (0x1000): a drive powered up with
        the gateway may still be booting. Raises CommissioningError, as a read does, when it has
        not answered within `wait` s (0: one read)."""
        start = time.monotonic()
        while True:
            try:
                self._variable(name, 0x1000, 0).raw
                return
            except (KeyError, SdoAbortedError):
                return  # it answers (a refusal is for check to tell in words)
            except SdoCommunicationError:
                if time.monotonic() - start + self.timeout > wait:
                    break
                time.sleep(min(0.2, self.timeout))
        node = self.nodes[name]
        raise CommissioningError(f"axis {name} (node {node.id}): no answer to an SDO read 0x1000.0 within "
                                 f"{max(wait, self.timeout):g} s (is the drive powered and on the bus with node ID "
                                 f"{node.id}?)")

    def scan(self, listen: float = 0.3) -> dict[int, str | None]:
        """Every node that answers on the bus, with the configured axis it is (None: not configured)."""
        self.network.scanner.reset()
        self.network.scanner.search()
        time.sleep(listen)
        by_node = {ax.node: name for name, ax in self.cfg.axes.items()}
        return {n: by_node.get(n) for n in sorted(self.network.scanner.nodes)}

    def info(self, name: str) -> DriveReport:
        ax = self.cfg.axes[name]
        r = DriveReport(name, ax.node)
        r.identity = {"device_type": self._read(name, 0x1000), "vendor_id": self._read(name, 0x1018, 1),
                      "product_code": self._read(name, 0x1018, 2), "revision": self._read(name, 0x1018, 3),
                      "serial": self._read(name, 0x1018, 4)}
        r.facts = {"supported_modes": self._read(name, 0x6502), "rated_torque_mNm": self._read(name, 0x6076),
                   "encoder_increments": self._read(name, 0x608F, 1), "mode": self._read(name, 0x6061)}
        return r

    def check(self, name: str) -> DriveReport:
        """What stands between this drive and the configuration (problems), and what was taken from where."""
        r = self.info(name)
        judge(r, self.nodes[name].object_dictionary, self.cfg.axes[name])
        return r

    def configure(self, name: str, checked: DriveReport | None = None) -> DriveReport:
        """Write the mapping, the cycle, CST, the heartbeats and the stop reactions; then NMT start
        (after a check, or on the report of one just made)."""
        r = checked if checked is not None else self.check(name)
        if r.problems:
            raise CommissioningError(f"axis {name} (node {r.node}): " + "; ".join(r.problems))
        cfg, node = self.cfg, self.nodes[name]
        node.nmt.state = "PRE-OPERATIONAL"
        for mapping, entries in mapping_for(cfg.axes[name].encoder.has_load_encoder).items():
            comm = COMMUNICATION[mapping]
            self._write(name, mapping, 0, 0)
            for k, (index, sub, size) in enumerate(entries, start=1):
                self._write(name, mapping, k, entry_value(index, sub, size))
            self._write(name, mapping, 0, len(entries))
            self._write(name, comm, 2, 1 if mapping != 0x1600 else 255)  # TPDOs on every SYNC
        period_ms = round(1000.0 / cfg.cycle_hz)
        self._write(name, 0x60C2, 1, period_ms)
        self._write(name, 0x60C2, 2, -3)
        self._write(name, 0x6060, 0, CST)
        shown = self._read(name, 0x6061)
        if shown != CST:
            raise CommissioningError(f"axis {name} (node {r.node}): 0x6060 = 10 (CST) was written but 0x6061 shows "
                                     f"{shown}: the drive did not take the mode")
        self._write(name, 0x1017, 0, round(cfg.axes[name].drive.heartbeat_period * 1000))
        self._write(name, 0x1016, 1, 0x7F << 16 | round(3000 * cfg.heartbeat_period))
        self._write(name, 0x605A, 0, 2)
        self._write(name, 0x605E, 0, 2)
        node.nmt.state = "OPERATIONAL"
        r.notes.append(f"configured: lashgate's PDO mapping, {period_ms} ms cycle, CST confirmed, heartbeats, "
                       "stop reactions; NMT started")
        return r


@contextmanager
def commissioning(cfg: MachineConfig, with_emulator: bool, timeout: float = 1.0):
    """A Commissioner on the configured bus (with the built-in emulator in its own thread, in real
    time, when asked)."""
    from gateway.runners.session import emulated

    with emulated(cfg, with_emulator):
        network = canopen.Network()
        try:
            network.connect(interface=cfg.bus.interface, channel=cfg.bus.channel, bitrate=cfg.bus.bitrate)
        except (OSError, can.CanError, ValueError) as exc:
            raise CommissioningError(f"cannot open the bus {cfg.bus.interface}:{cfg.bus.channel}: {exc}") from None
        try:
            yield Commissioner(network, cfg, timeout)
        finally:
            network.disconnect()


def preflight(cfg: MachineConfig, with_emulator: bool, timeout: float = 1.0, wait: float = 0.0) -> list[str]:
    """Before a session on CiA 402 drives: every drive answers (within `wait` s: it may still be
    booting) and can do what its axis needs, and gets lashgate's mapping, cycle, CST, heartbeats
    and stop reactions, then NMT start, as `lashgate drives configure` does. Raises
    CommissioningError naming the axis and the object at the first drive that cannot; returns a
    line per drive of what was done."""
    if not any(ax.drive.profile == "cia402" for ax in cfg.axes.values()):
        return []
    done = []
    with commissioning(cfg, with_emulator, timeout) as c:
        names = [name for name, ax in cfg.axes.items() if ax.drive.profile == "cia402"]
        deadline = time.monotonic() + wait
        for name in names:
            c.wait_for(name, max(0.0, deadline - time.monotonic()))
        reports = {name: c.check(name) for name in names}
        problems = [f"axis {name} (node {r.node}): {p}" for name, r in reports.items() for p in r.problems]
        if problems:
            raise CommissioningError("the drives cannot run this configuration: " + "; ".join(problems))
        for name, checked in reports.items():
            report = c.configure(name, checked)
            done.append(f"axis {name} (node {report.node}): " + "; ".join(report.notes))
    return done
