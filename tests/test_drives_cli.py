"""lashgate drives scan | info | check | configure against emulated CiA 402 drives, and the
refusals a user meets: an EDS without CST, a malformed EDS, a node that does not answer, a drive
on another node than configured."""

from __future__ import annotations

import json
import threading
from pathlib import Path

import can
from click.testing import CliRunner

from emulator.cia402_drive import EMULATED_EDS
from emulator.core import EmulatorCore
from gateway.cli import main
from gateway.config import load_config
from gateway.runners.realtime import RealTimeRunner


def machine(tmp_path: Path, extra: str = "", channel: str = "lashgate-drives-test") -> Path:
    path = tmp_path / "m.toml"
    path.write_text(f'base = "motion-base-3dof-cia402"\n[bus]\nchannel = "{channel}"\n{extra}')
    return path


def eds_edited(tmp_path: Path, name: str, section: str, old: str, new: str) -> Path:
    """The emulated drive's EDS with `old` replaced by `new` once, from [section] on."""
    eds = tmp_path / name
    text = EMULATED_EDS.read_text()
    at = text.index(f"[{section}]")
    eds.write_text(text[:at] + text[at:].replace(old, new, 1))
    return eds


def invoke(*args):
    return CliRunner().invoke(main, ["drives", *args])


def test_scan_info_check_and_configure_against_the_emulated_drives(tmp_path):
    path = machine(tmp_path)
    r = invoke("scan", "-c", str(path), "--json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout) == {"nodes": {"1": "front", "2": "rear_left", "3": "rear_right"}, "missing": {}}
    r = invoke("check", "-c", str(path), "--json")
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)["drives"]
    assert [d["problems"] for d in doc] == [[], [], []] and doc[0]["identity"]["serial"] == 0x1001
    r = invoke("configure", "-c", str(path), "--axis", "front")
    assert r.exit_code == 0, r.output
    assert "CST confirmed" in r.output and "NMT started" in r.output


def test_a_drive_whose_eds_lacks_cst_is_refused_naming_the_object(tmp_path):
    eds = tmp_path / "no-cst.eds"
    eds.write_text(EMULATED_EDS.read_text().replace("DefaultValue=0x00000200", "DefaultValue=0x00000000"))
    path = machine(tmp_path, f'[axis_defaults.drive]\neds = "{eds}"\n')
    r = invoke("check", "-c", str(path), "--axis", "front")
    assert r.exit_code == 1 and "0x6502" in r.output and "bit 9" in r.output, r.output
    r = invoke("configure", "-c", str(path), "--axis", "front")
    assert r.exit_code == 1 and "0x6502" in r.output and "Traceback" not in r.output, r.output


def test_a_malformed_eds_is_a_usage_error_in_one_line(tmp_path):
    eds = tmp_path / "bad.eds"
    eds.write_text("[1000]\nParameterName=x\nObjectType=0x7\nDataType=zz\n")
    path = machine(tmp_path, f'[axis_defaults.drive]\neds = "{eds}"\n')
    r = invoke("info", "-c", str(path), "--no-emulator")
    assert r.exit_code == 2 and "cannot be read" in r.output and "Traceback" not in r.output, r.output


def test_a_node_that_does_not_answer_is_a_runtime_error(tmp_path):
    r = invoke("info", "-c", str(machine(tmp_path, channel="lashgate-nobody")), "--no-emulator", "--timeout", "0.2")
    assert r.exit_code == 1 and "no answer" in r.output and "node 1" in r.output, r.output


def test_a_drive_on_another_node_than_configured_is_found_and_named(tmp_path):
    channel = "lashgate-drives-elsewhere"
    real = load_config(machine(tmp_path, channel=channel))
    emulator = EmulatorCore(real)  # the drives on nodes 1..3
    bus = can.Bus(interface="virtual", channel=channel)
    stop = threading.Event()
    thread = threading.Thread(target=RealTimeRunner(emulator, bus, 0.002).run, kwargs={"stop": stop}, daemon=True)
    thread.start()
    try:
        wrong = tmp_path / "wrong"
        wrong.mkdir()
        r = invoke("scan", "-c", str(machine(wrong, "[axis.front]\nnode = 5\n", channel=channel)), "--no-emulator",
                   "--json")
    finally:
        stop.set()
        thread.join(2.0)
        bus.shutdown()
    assert r.exit_code == 1, r.output
    doc = json.loads(r.stdout)
    assert doc["nodes"]["1"] is None and doc["missing"] == {"front": 5}


def test_a_mapping_over_8_bytes_is_refused_naming_the_pdo(tmp_path):
    """A drive whose position actual value is 64 bits: statusword + position no longer fit TPDO1."""
    eds = eds_edited(tmp_path, "wide.eds", "6064", "DataType=0x0004", "DataType=0x0015")
    path = machine(tmp_path, f'[axis_defaults.drive]\neds = "{eds}"\n')
    r = invoke("check", "-c", str(path), "--axis", "front")
    assert r.exit_code == 1, r.output
    assert "0x1A00" in r.output and "80 bits" in r.output and "8 bytes" in r.output, r.output
    assert "Traceback" not in r.output


def test_a_drive_without_a_load_encoder_maps_position_actual_in_its_place_and_runs(tmp_path):
    """A drive without a second encoder has no 0x60E4 to map: with the load encoder configured that
    is a problem naming it; without one (load_counts_per_rev = 0) TPDO2 carries position actual
    0x6064 in its place, the drive is configured and the machine runs on the motor encoder."""
    import re

    eds = tmp_path / "no-load-encoder.eds"
    text = re.sub(r"(?ms)^\[60E4(sub\d+)?\]\n.*?(?=^\[)", "", EMULATED_EDS.read_text())
    eds.write_text(text.replace("DefaultValue=0x60E40120", "DefaultValue=0x60640020", 1))
    drive = f'[axis_defaults.drive]\neds = "{eds}"\n'
    r = invoke("check", "-c", str(machine(tmp_path, drive)), "--axis", "front")
    assert r.exit_code == 1 and "0x60E4" in r.output and "Traceback" not in r.output, r.output
    path = machine(tmp_path, drive + "[axis_defaults.encoder]\nload_counts_per_rev = 0\n")
    r = invoke("check", "-c", str(path), "--json")
    assert r.exit_code == 0, r.output
    assert [d["problems"] for d in json.loads(r.stdout)["drives"]] == [[], [], []]
    r = invoke("configure", "-c", str(path), "--axis", "front")
    assert r.exit_code == 0 and "CST confirmed" in r.output, r.output
    r = CliRunner().invoke(main, ["run", "-c", str(path), "-d", "1", "--json"])
    assert r.exit_code == 0, r.output
    axes = json.loads(r.stdout)["axes"]
    assert {a["controlled_variable"] for a in axes.values()} == {"motor_position"}
    assert all(a["fault"] is None for a in axes.values()), axes


def test_a_drive_that_reports_no_rated_torque_is_refused_not_said_to_agree(tmp_path):
    """0x6071 is in per mille of 0x6076: a drive whose motor data is not entered (0x6076 = 0) cannot
    be given a torque that means anything."""
    eds = eds_edited(tmp_path, "no-rated.eds", "6076", "DefaultValue=2520", "DefaultValue=0")
    path = machine(tmp_path, f'[axis_defaults.drive]\neds = "{eds}"\n')
    r = invoke("check", "-c", str(path), "--axis", "front")
    assert r.exit_code == 1, r.output
    assert "0x6076" in r.output and "agrees" not in r.output and "Traceback" not in r.output, r.output
    r = invoke("configure", "-c", str(path), "--axis", "front")
    assert r.exit_code == 1 and "0x6076" in r.output, r.output


def test_an_sdo_abort_during_configure_is_told_in_words_naming_the_object(tmp_path):
    """A drive whose interpolation period is read-only refuses the write: the abort's code and
    its CiA 301 words, the axis, the node and the object, in one line."""
    eds = eds_edited(tmp_path, "ro.eds", "60C2sub1", "AccessType=rw", "AccessType=ro")
    path = machine(tmp_path, f'[axis_defaults.drive]\neds = "{eds}"\n')
    r = invoke("configure", "-c", str(path), "--axis", "front")
    assert r.exit_code == 1, r.output
    assert "0x60C2.1" in r.output and "node 1" in r.output and "read only" in r.output.lower(), r.output
    assert "Traceback" not in r.output


def test_run_configures_the_drives_before_enabling_and_refuses_one_that_cannot(tmp_path):
    from gateway.cli import main as cli

    r = CliRunner().invoke(cli, ["run", "-c", str(machine(tmp_path)), "-d", "0.5"])
    assert r.exit_code == 0, r.output
    assert r.output.count("CST confirmed") == 3 and "NMT started" in r.output, r.output
    eds = tmp_path / "no-cst.eds"
    eds.write_text(EMULATED_EDS.read_text().replace("DefaultValue=0x00000200", "DefaultValue=0x00000000"))
    bad = tmp_path / "bad"
    bad.mkdir()
    r = CliRunner().invoke(cli, ["run", "-c", str(machine(bad, f'[axis_defaults.drive]\neds = "{eds}"\n')),
                                 "-d", "0.5"])
    assert r.exit_code == 1 and "0x6502" in r.output and "--no-drive-check" in r.output, r.output
    assert "Traceback" not in r.output


def test_run_waits_for_drives_that_are_still_booting_and_names_one_that_never_answers(tmp_path):
    """Drives powered up with the gateway answer a while after it starts: run waits up to
    --drive-wait for each, then configures and runs; a drive that never answers is exit 1 naming it."""
    from gateway.cli import main as cli

    channel = "lashgate-drives-booting"
    path = machine(tmp_path, channel=channel)
    emulator = EmulatorCore(load_config(path))
    bus = can.Bus(interface="virtual", channel=channel)
    stop = threading.Event()
    runner = RealTimeRunner(emulator, bus, 0.002)
    booting = threading.Timer(1.5, lambda: runner.run(stop=stop))  # the drives come up 1.5 s late
    booting.daemon = True
    booting.start()
    try:
        r = CliRunner().invoke(cli, ["run", "-c", str(path), "--no-emulator", "-d", "0.3", "--drive-wait", "20"])
    finally:
        stop.set()
        booting.cancel()
        booting.join(5.0)
        bus.shutdown()
    assert r.exit_code == 0, r.output
    assert r.output.count("CST confirmed") == 3, r.output
    nobody = tmp_path / "nobody"
    nobody.mkdir()
    r = CliRunner().invoke(cli, ["run", "-c", str(machine(nobody, channel="lashgate-drives-none")), "--no-emulator",
                                 "-d", "0.3", "--drive-wait", "2"])
    assert r.exit_code == 1 and "axis front (node 1)" in r.output and "within 2 s" in r.output, r.output
    assert "Traceback" not in r.output
