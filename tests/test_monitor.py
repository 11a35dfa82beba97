"""lashgate monitor and record, watching a real session on the in-process virtual bus."""

from __future__ import annotations

import json
import threading
import time

import can
import cantools
import pytest
from click.testing import CliRunner

from gateway.cli import main
from gateway.config import load_preset
from gateway.resources import dbc_path
from gateway.runners.lifecycle import run_session


def _session(seconds: float) -> threading.Thread:
    cfg = load_preset("motion-base-3dof")
    th = threading.Thread(target=run_session, args=(cfg, seconds), kwargs={"with_emulator": True}, daemon=True)
    th.start()
    from can.interfaces import virtual

    deadline = time.monotonic() + 30.0
    while not virtual.channels.get(cfg.bus.channel):  # the session is on its bus: there is something to watch
        assert time.monotonic() < deadline, "the session never opened its bus"
        time.sleep(0.01)
    return th


def test_monitor_decodes_every_axis_of_a_running_session():
    th = _session(3.0)
    r = CliRunner().invoke(main, ["monitor", "-d", "2", "--json"])
    th.join()
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["bad"] == 0 and doc["foreign"] == 0 and doc["frames"] > 1000
    assert 0.1 < doc["bus_load"] < 0.6  # 46 % typical at 500 Hz; less when a busy host slows the session
    # the paced session runs slower than the wall clock when the host is busy: every axis answers
    # each SYNC it was sent, whatever the rate the host allowed
    sync_rate = doc["kinds"]["Sync"] / doc["span_s"]
    assert 100 < sync_rate < 600
    for a in doc["axes"].values():
        assert a["state"] == "enabled" and a["enable"] is True
        assert a["feedback_rate"] == pytest.approx(sync_rate, rel=0.03)
        assert a["command_rate"] == pytest.approx(sync_rate, rel=0.03)
        assert a["position"] is not None and a["load_position"] is not None


def test_record_writes_every_frame_in_a_format_cantools_decodes(tmp_path):
    out = tmp_path / "bus.log"
    th = _session(2.5)
    r = CliRunner().invoke(main, ["record", str(out), "-d", "1.5"])
    th.join()
    assert r.exit_code == 0, r.output
    db = cantools.database.load_file(str(dbc_path()))
    frames = list(can.LogReader(str(out)))
    assert len(frames) > 500
    assert all(db.get_message_by_frame_id(f.arbitration_id) for f in frames)
    assert f"{len(frames)} frames" in r.stderr


def test_record_refuses_a_format_python_can_cannot_write(tmp_path):
    r = CliRunner().invoke(main, ["record", str(tmp_path / "bus.xyz"), "-d", "0.1"])
    assert r.exit_code == 2 and "python-can writes no .xyz logs" in r.output
