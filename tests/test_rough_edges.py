"""Small things a new user hits: each a one-line answer with the right exit code."""

from __future__ import annotations

import os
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


@pytest.mark.parametrize("command", [["monitor", "-d", "0.2"], ["record", "out.log", "-d", "0.2"]])
def test_monitor_and_record_refuse_the_in_process_virtual_bus_with_nothing_on_it(tmp_path, command, monkeypatch):
    monkeypatch.chdir(tmp_path)
    r = CliRunner().invoke(main, command)
    assert r.exit_code == 2 and "inside one process" in r.output and "--log" in r.output, r.output


def test_plot_does_not_overwrite_a_picture_it_was_not_told_to(tmp_path):
    import can

    rec = tmp_path / "s.log"
    with can.Logger(str(rec)) as log:
        log(can.Message(arbitration_id=0x080, data=b"\x00", timestamp=1.0))
    (tmp_path / "s.png").write_bytes(b"a picture someone kept")
    r = CliRunner().invoke(main, ["plot", str(rec)])
    assert r.exit_code == 2 and "exists" in r.output and "-o" in r.output
    assert (tmp_path / "s.png").read_bytes() == b"a picture someone kept"


def test_every_command_has_help_and_the_socket_option_has_run_s_name():
    for name, cmd in main.commands.items():
        assert cmd.help or cmd.callback.__doc__, name
    for name in ("status", "arm", "park", "estop", "reset"):
        r = CliRunner().invoke(main, [name, "--help"])
        assert "--status-socket" in r.output and len(r.output.split("Options:")[0].strip().splitlines()) > 1, name
    r = CliRunner().invoke(main, ["estop", "--status-socket", "/nonexistent/x.sock"])
    assert r.exit_code == 1


def test_send_motion_says_what_it_sent_when_stopped_by_sigterm():
    import signal
    import subprocess
    import sys
    import time

    proc = subprocess.Popen([sys.executable, "-m", "gateway", "send-motion", "--to", "127.0.0.1:47998"],
                            stderr=subprocess.PIPE, text=True)
    time.sleep(2.0)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=20)
    assert proc.returncode == 0 and "datagrams sent" in err and "stopped by a signal" in err, err


def test_quiet_and_verbose_set_the_log_level():
    import logging

    CliRunner().invoke(main, ["-q", "config", "check", "motion-base-3dof"])
    assert logging.getLogger().level == logging.ERROR
    CliRunner().invoke(main, ["-vv", "config", "check", "motion-base-3dof"])
    assert logging.getLogger().level == logging.DEBUG


def _commands(group, prefix=()):
    for name, cmd in group.commands.items():
        yield prefix + (name,), cmd
        if hasattr(cmd, "commands"):
            yield from _commands(cmd, prefix + (name,))


def test_a_file_a_command_writes_is_named_with_output_everywhere():
    writers = []
    for path, cmd in _commands(main):
        names = {o for p in cmd.params for o in getattr(p, "opts", [])}
        assert "--out" not in names, path
        if "--output" in names:
            writers.append(path)
    assert {("tune",), ("identify",), ("plot",)} <= set(writers)


@pytest.mark.parametrize("command", [["tune", "--budget", "1", "--output"], ["identify", "--axis", "front", "--output"],
                                     ["tune", "--report"], ["bench", "tue-models", "--plot"],
                                     ["analyze", "limit-cycles", "--plot"], ["run", "-d", "1", "--log"], ["record"]])
def test_a_missing_output_directory_is_refused_before_the_work(tmp_path, command):
    target = str(tmp_path / "nowhere" / ("x.blf" if command[-1] in ("--log", "record") else "x.png"))
    r = CliRunner().invoke(main, command + [target])
    assert r.exit_code == 2 and "no directory" in r.output, r.output
    assert r.output.startswith("Usage:")  # refused as the options are read, before any work


def test_a_picture_that_cannot_be_written_is_a_one_line_error(tmp_path):
    unwritable = tmp_path / "ro"
    unwritable.mkdir()
    unwritable.chmod(0o500)
    target = unwritable / "x.png" if os.geteuid() else "/proc/x.png"  # root writes anywhere but /proc
    r = CliRunner().invoke(main, ["analyze", "limit-cycles", "--plot", str(target)])
    assert r.exit_code == 1 and "cannot write" in r.output and "Traceback" not in r.output, r.output


def _float_options():
    """Every float option of every command (groups walked), as (argv to the command, option name, its type)."""
    import click

    def walk(cmd, path):
        if isinstance(cmd, click.Group):
            for name, sub in cmd.commands.items():
                yield from walk(sub, path + [name])
            return
        for p in cmd.params:
            if isinstance(p, click.Option) and isinstance(p.type, click.types.FloatParamType):
                yield path, p.opts[0], p.type
    return list(walk(main, []))


def test_no_float_option_takes_nan_or_infinity():
    """click's own FloatRange lets "nan" through every bound: `run -d nan` ran 6 cycles and said
    nothing, `send-motion --rate nan` flooded the input with 14,561 datagrams in 0.2 s and
    `latency-test -d nan` ended in a traceback. Every float option refuses it, with exit 2."""
    from gateway.cli.common import Number

    options = _float_options()
    assert len(options) >= 15, options  # the walk found the commands' options
    for path, opt, kind in options:
        assert isinstance(kind, Number), (path, opt)  # a new option cannot come in as a plain float
        for value in ("nan", "inf", "-inf"):
            r = CliRunner().invoke(main, [*path, opt, value])
            assert r.exit_code == 2 and "Traceback" not in r.output, (path, opt, value, r.output)
            assert "not a finite number" in r.output or "not in the range" in r.output, (path, opt, value, r.output)
    r = CliRunner().invoke(main, ["send-motion", "--rate", "nan"])
    assert r.exit_code == 2 and "'nan' is not a finite number" in r.output
