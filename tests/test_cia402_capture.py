"""A capture of a CiA 402 run, decoded by an independent implementation: the canopen package's
own PDO maps, built from the EDS lashgate ships for its emulated drive, value for value against
what the gateway's codec read from the same frames."""

from __future__ import annotations

import math
from pathlib import Path

import can
import canopen
import pytest

from gateway.config import load_preset
from gateway.fieldbus.codec import codec_for
from gateway.protocol.cia402 import Cia402Command, Cia402Motion, Cia402Status
from gateway.runners.lifecycle import run_session

EDS = Path(__file__).resolve().parents[1] / "emulator" / "eds" / "lashgate-cst-drive.eds"


def pdo_maps(node: int) -> dict[int, object]:
    net = canopen.Network()
    n = net.add_node(node, canopen.import_od(str(EDS), node))
    n.tpdo.read(from_od=True)
    n.rpdo.read(from_od=True)
    return {m.cob_id: m for m in list(n.tpdo.map.values()) + list(n.rpdo.map.values()) if m.enabled or m.cob_id}


def test_a_cia402_capture_decodes_with_canopen_s_pdo_maps_as_the_gateway_read_it(tmp_path):
    cfg = load_preset("motion-base-3dof-cia402")
    log = tmp_path / "run.log"
    run_session(cfg, 1.5, with_emulator=True, log_path=log)
    codec = codec_for(cfg)
    maps = {cob: m for ax in cfg.axes.values() for cob, m in pdo_maps(ax.node).items()}
    checked = {Cia402Status: 0, Cia402Motion: 0, Cia402Command: 0}
    for frame in can.LogReader(str(log)):
        msg = codec.decode(frame)
        if type(msg) not in checked:
            continue
        pdo = maps[frame.arbitration_id]
        assert len(frame.data) * 8 == pdo.length, pdo.name
        pdo.data = bytearray(frame.data)
        raw = {v.index: v.raw for v in pdo.map}
        s = codec.scalings[msg.node]
        if isinstance(msg, Cia402Status):
            assert raw[0x6041] == msg.statusword
            assert raw[0x6064] * s.motor_rad_per_count == pytest.approx(msg.position, abs=1e-12)
        elif isinstance(msg, Cia402Motion):
            assert raw[0x606C] * s.motor_rad_per_count == pytest.approx(msg.velocity, abs=1e-12)
            assert raw[0x60E4] * s.load_rad_per_count == pytest.approx(msg.load_position, abs=1e-12)
        else:
            assert raw[0x6040] == msg.controlword
            assert raw[0x6071] * 1e-3 * s.rated_torque == pytest.approx(msg.torque, abs=1e-9)
        checked[type(msg)] += 1
    assert min(checked.values()) > 1000, checked


def test_the_shipped_eds_says_what_the_gateway_needs_of_a_cst_drive():
    od = canopen.import_od(str(EDS), 1)
    assert od[0x6502].default & (1 << 9), "cyclic synchronous torque supported"
    assert od[0x1000].default & 0xFFFF == 402
    cfg = load_preset("motion-base-3dof-cia402").axes["front"]
    # 0x6076 is the motor's rated torque in mN·m; the axis' rated torque is at the gearbox output
    assert od[0x6076].default * 1e-3 * cfg.drive.gear_ratio == pytest.approx(cfg.drive.rated_torque, rel=1e-3)
    assert math.isclose(od[0x608F][1].default, cfg.encoder.motor_counts_per_rev)
