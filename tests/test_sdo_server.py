"""The emulated CiA 402 drive's SDO server, driven by an independent client: the canopen
package's SdoClient, over a python-can virtual bus with the emulator running in real time."""

from __future__ import annotations

import threading

import can
import canopen
import pytest
from canopen.sdo.exceptions import SdoAbortedError

from emulator.cia402_drive import EMULATED_EDS
from emulator.core import EmulatorCore
from gateway.config import load_preset
from gateway.runners.realtime import RealTimeRunner

CFG = load_preset("motion-base-3dof-cia402")
CHANNEL = "lashgate-sdo-test"


@pytest.fixture(scope="module")
def node():
    emulator = EmulatorCore(CFG)
    bus = can.Bus(interface="virtual", channel=CHANNEL)
    stop = threading.Event()
    thread = threading.Thread(target=RealTimeRunner(emulator, bus, 0.002).run, kwargs={"stop": stop}, daemon=True)
    thread.start()
    network = canopen.Network()
    network.connect(interface="virtual", channel=CHANNEL)
    n = network.add_node(2, canopen.import_od(str(EMULATED_EDS), 2))
    n.sdo.RESPONSE_TIMEOUT = 2.0
    yield n, emulator
    network.disconnect()
    stop.set()
    thread.join(2.0)
    bus.shutdown()


def test_expedited_and_segmented_uploads(node):
    n, _ = node
    assert n.sdo.upload(0x1018, 4) == (2 + 0x1000).to_bytes(4, "little")  # the serial number, $NODEID based
    assert n.sdo[0x1008].raw == "lashgate emulated CST drive"  # 27 bytes: segmented
    assert n.sdo[0x6502].raw & (1 << 9)


def test_expedited_and_segmented_downloads_take_effect(node):
    n, emulator = node
    n.sdo[0x1017].raw = 250
    assert emulator.canopen[2].sdo.value(0x1017) == 250
    n.sdo[0x2000].raw = "rear_left, 204:1 gear"  # more than 4 bytes: segmented
    assert n.sdo[0x2000].raw == "rear_left, 204:1 gear"


@pytest.mark.parametrize("index, sub, value, code", [
    (0x6041, 0, 7, 0x06010002),  # the statusword is read-only
    (0x5000, 0, 1, 0x06020000),  # no such object
    (0x1018, 9, 1, 0x06090011),  # no such sub-index
    (0x6060, 0, 8, 0x06090030),  # a mode this drive does not have
    (0x1A00, 1, 0x60770010, 0x06040041),  # a mapping it cannot transmit
])
def test_refusals_are_the_standard_abort_codes(node, index, sub, value, code):
    n, _ = node
    with pytest.raises(SdoAbortedError) as err:
        n.sdo.download(index, sub, value.to_bytes(4, "little") if index != 0x6060 else bytes([value]))
    assert err.value.code == code


def test_live_objects_read_the_drive(node):
    n, emulator = node
    assert n.sdo[0x6041].raw & 0x4F == 0x40  # switch on disabled: no gateway has started it
    assert n.sdo[0x6061].raw == 10
