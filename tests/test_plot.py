"""lashgate plot: a recorded session (any python-can format) drawn per axis, with its figures."""

from __future__ import annotations

import json

import can
import pytest
from click.testing import CliRunner

from gateway.cli import main
from gateway.config import load_preset
from gateway.protocol import TorqueCommand
from harness import Machine


@pytest.fixture(scope="module")
def session():
    m = Machine(load_preset("motion-base-3dof"))
    m.gateway.enable(0.0)
    m.run(3.0)
    return m


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".csv", ".log"])
def test_plot_draws_a_recorded_session_and_counts_its_frames_and_crossings(tmp_path, session, suffix):
    path = tmp_path / f"session{suffix}"
    with can.Logger(str(path)) as log:
        for t, _, f in session.frames:
            f.timestamp = 1000.0 + t
            log(f)
    out = tmp_path / "session.png"
    r = CliRunner().invoke(main, ["plot", str(path), "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert out.stat().st_size > 10_000 and doc["plot"] == str(out)
    assert doc["frames"] == len(session.frames) and doc["bad_frames"] == 0
    for name, a in doc["axes"].items():
        node = session.cfg.axes[name].node
        sent = sum(1 for _, msg in session.decoded(sender=0) if isinstance(msg, TorqueCommand) and msg.node == node)
        assert a["commands"] == sent
        assert a["gap_crossings"] >= 2  # the cue reverses every axis within 3 s
        assert 0.0 < a["motor_minus_load_span"] < 0.02


def test_plot_refuses_an_unreadable_file_and_a_missing_directory(tmp_path):
    bad = tmp_path / "bad.log"
    bad.write_text("not a log\n")
    r = CliRunner().invoke(main, ["plot", str(bad)])
    assert r.exit_code == 1 and "cannot read" in r.output
    r = CliRunner().invoke(main, ["plot", str(bad), "-o", str(tmp_path / "none" / "x.png")])
    assert r.exit_code == 2 and "no directory" in r.output
