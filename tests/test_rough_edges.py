"""Small things a new user hits: each a one-line answer with the right exit code."""

from __future__ import annotations

import tomllib

import pytest
from click.testing import CliRunner

from gateway.cli import main


@pytest.mark.parametrize("content", [b"", b"\x00\x01garbage" * 20])
@pytest.mark.parametrize("command", ["plot", "replay"])
def test_an_empty_or_garbage_recording_is_a_one_line_error(tmp_path, command, content):
    path = tmp_path / "rec.blf"
    path.write_bytes(content)
    r = CliRunner().invoke(main, [command, str(path)])
    assert r.exit_code == 1 and "cannot read" in r.output, r.output
    assert isinstance(r.exception, SystemExit) and "Traceback" not in r.output


def test_an_unknown_bus_interface_is_refused_by_the_config_check(tmp_path):
    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof"\n[bus]\ninterface = "nonsense"\n')
    r = CliRunner().invoke(main, ["config", "check", str(path)])
    assert r.exit_code == 2 and "bus.interface" in r.output and "socketcan" in r.output


def test_options_that_would_be_ignored_are_refused():
    r = CliRunner().invoke(main, ["run", "--status-socket", "/tmp/nowhere.sock", "-d", "1"])
    assert r.exit_code == 2 and "--status-socket" in r.output
    r = CliRunner().invoke(main, ["run", "--log-max-bytes", "1000", "-d", "1"])
    assert r.exit_code == 2 and "--log" in r.output


def test_a_preset_can_be_printed_to_start_a_machine_file_and_checked_with_c():
    r = CliRunner().invoke(main, ["config", "show", "motion-base-3dof"])
    assert r.exit_code == 0 and tomllib.loads(r.stdout)["name"] == "motion-base-3dof"
    assert CliRunner().invoke(main, ["config", "show", "nope"]).exit_code == 2
    assert CliRunner().invoke(main, ["config", "check", "-c", "motion-base-3dof"]).exit_code == 0
