"""lashgate run, the main job: real time, virtual bus, built-in emulator, candump log."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import threading
from pathlib import Path

import cantools

from gateway.resources import dbc_path

ROOT = Path(__file__).resolve().parents[1]


def lashgate(*args, timeout=60):
    return subprocess.run([sys.executable, "-m", "gateway", *args], capture_output=True, text=True,
                          timeout=timeout, stdin=subprocess.DEVNULL)


def test_run_prints_the_per_axis_table_for_three_axes_and_exits_0(tmp_path):
    log = tmp_path / "session.log"
    proc = lashgate("run", "--duration", "2", "--log", str(log))
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.splitlines()
    assert lines[0].split()[:4] == ["axis", "node", "final", "state"]
    for name in ("front", "rear_left", "rear_right"):
        assert any(line.startswith(name) for line in lines), proc.stdout
    assert "late" in proc.stdout and "frames sent" in proc.stdout

    # every frame of the log decodes with the DBC, and all the protocol's kinds are there
    db = cantools.database.load_file(str(dbc_path()))
    seen, count = set(), 0
    for line in log.read_text().splitlines():
        ts, channel, frame, direction = line.split()
        can_id, data = frame.split("#")
        msg = db.get_message_by_frame_id(int(can_id, 16))
        msg.decode(bytes.fromhex(data))
        seen.add(msg.name.rstrip("0123456789").rstrip("_"))
        count += 1
    assert count > 2000
    assert {"SYNC", "COMMAND", "FEEDBACK", "LOAD_FEEDBACK", "HEARTBEAT", "GATEWAY_HEARTBEAT"} <= seen

    # and the cantools command line reads it as it is
    decoded = subprocess.run([sys.executable, "-m", "cantools", "decode", "--single-line", str(dbc_path())],
                             input=log.read_text(), capture_output=True, text=True, timeout=120)
    assert decoded.returncode == 0
    assert "Unknown" not in decoded.stdout and "FEEDBACK_1(" in decoded.stdout


def test_run_json_summary():
    proc = lashgate("run", "--duration", "1", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["machine"] == "motion-base-3dof" and len(doc["axes"]) == 3
    for a in doc["axes"].values():
        assert a["fault"] is None and a["feedback_received"] > 300
        assert a["rms_error"] < 0.01  # rad: the cabin follows the cue to within the play


def test_run_on_a_bus_that_does_not_exist_is_a_runtime_failure(tmp_path):
    cfg = (ROOT / "config" / "motion-base-3dof.toml").read_text().replace(
        'interface = "virtual"\nchannel = "lashgate"', 'interface = "socketcan"\nchannel = "nosuchcan0"')
    path = tmp_path / "real.toml"
    path.write_text(cfg)
    proc = lashgate("run", "--config", str(path), "--duration", "1")
    assert proc.returncode == 1
    assert "cannot open socketcan bus 'nosuchcan0'" in proc.stderr


def test_the_installed_command_finds_its_data_outside_the_checkout(tmp_path):
    script = Path(sys.executable).with_name("lashgate")
    if not script.exists():
        import pytest
        pytest.skip("lashgate is not installed in this environment")
    proc = subprocess.run([str(script), "config", "check", "motion-base-3dof"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert "3 axes" in proc.stdout or "front" in proc.stdout


def test_sigterm_stops_the_run_with_the_drives_left_disabled_and_the_table_printed(tmp_path):
    import signal
    import time

    log = tmp_path / "stopped.log"
    proc = subprocess.Popen([sys.executable, "-m", "gateway", "run", "--duration", "0", "--log", str(log)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL)
    deadline = time.monotonic() + 30
    while (not log.exists() or log.stat().st_size < 20000) and time.monotonic() < deadline:
        time.sleep(0.1)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err
    assert "front" in out and "final state" in out
    db = cantools.database.load_file(str(dbc_path()))
    last = {}
    for line in log.read_text().splitlines():
        can_id, data = line.split()[2].split("#")
        msg = db.get_message_by_frame_id(int(can_id, 16))
        if msg.name.startswith("COMMAND_"):
            last[msg.name] = msg.decode(bytes.fromhex(data))
    assert set(last) == {"COMMAND_1", "COMMAND_2", "COMMAND_3"}
    assert all(v["Enable"] == 0 and v["TargetTorque"] == 0 for v in last.values())


def test_emulate_runs_the_drives_alone_and_reports():
    proc = lashgate("emulate", "--duration", "0.5")
    assert proc.returncode == 0, proc.stderr
    assert "front (node 1)" in proc.stderr and "0 watchdog trips" in proc.stderr


def test_run_with_reset_faults_enables_after_clearing():
    proc = lashgate("run", "--duration", "0.5", "--reset-faults", "--json")
    assert proc.returncode == 0, proc.stderr
    assert all(a["fault"] is None and a["feedback_received"] > 100 for a in json.loads(proc.stdout)["axes"].values())


def test_log_files_python_can_cannot_write_are_refused_clearly(tmp_path):
    unknown = lashgate("run", "--duration", "0.2", "--log", str(tmp_path / "x.xyz"))
    assert unknown.returncode == 2 and "python-can writes no .xyz logs" in unknown.stderr
    nowhere = lashgate("run", "--duration", "0.2", "--log", str(tmp_path / "no" / "such" / "dir.log"))
    assert nowhere.returncode == 2 and "no directory" in nowhere.stderr  # refused before the run
    unwritable = lashgate("run", "--duration", "0.2", "--log", "/proc/lashgate-test.log")  # even root cannot
    assert unwritable.returncode == 1 and "cannot write the log" in unwritable.stderr
    assert "Traceback" not in unknown.stderr + nowhere.stderr + unwritable.stderr


def test_the_six_arm_machine_fits_one_bus_at_its_rate_and_controls_every_arm():
    load = json.loads(lashgate("busload", "--config", "motion-base-6dof", "--json").stdout)
    assert load["fits"] and load["cycle_hz"] < load["max_cycle_hz_within_limit"] < 500.0  # not at the 3-DOF rate
    proc = lashgate("run", "--config", "motion-base-6dof", "--duration", "3", "--json")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert sorted(a["node"] for a in doc["axes"].values()) == [1, 2, 3, 4, 5, 6]
    play = math.radians(0.25)
    for name, a in doc["axes"].items():
        assert a["fault"] is None and a["feedback_received"] >= 0.9 * doc["cycles"], (name, a)
        assert 0.0 < a["rms_error"] < play, (name, a)  # each arm followed its own cue


def test_run_refuses_a_configuration_over_the_bus_budget_and_says_what_fits(tmp_path):
    text = (ROOT / "config" / "motion-base-3dof.toml").read_text().replace("cycle_hz = 500.0", "cycle_hz = 1000.0")
    path = tmp_path / "fast.toml"
    path.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "gateway", "run", "--config", str(path), "-d", "1"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "over bus.load_limit 70 %" in proc.stderr and "lower cycle_hz to 651 Hz" in proc.stderr


def test_the_service_notifies_systemd_and_rotates_its_recording_without_losing_frames(tmp_path):
    """Type=notify: READY=1, WATCHDOG=1 pings, STOPPING=1 on a real notify socket; --log-max-bytes
    rotates the candump recording and every frame sent or received is in one of the files."""
    import socket as so

    import can

    notify = so.socket(so.AF_UNIX, so.SOCK_DGRAM)
    notify.bind(str(tmp_path / "notify.sock"))
    notify.settimeout(0.5)
    messages, done = [], threading.Event()

    def systemd():  # reads the socket as systemd would
        while not done.is_set():
            try:
                messages.append(notify.recv(4096).decode())
            except OSError:
                continue

    reader = threading.Thread(target=systemd, daemon=True)
    reader.start()
    env = dict(os.environ, NOTIFY_SOCKET=str(tmp_path / "notify.sock"), WATCHDOG_USEC="400000")
    log = tmp_path / "rec.log"
    proc = subprocess.run([sys.executable, "-m", "gateway", "run", "--input-port", "47399", "--status-socket",
                           str(tmp_path / "s.sock"), "-d", "3", "--json", "--log", str(log),
                           "--log-max-bytes", "200000"], capture_output=True, text=True, timeout=120, env=env)
    done.set()
    reader.join()
    assert proc.returncode == 0, proc.stderr
    assert messages[0].startswith("READY=1") and messages[-1] == "STOPPING=1", messages
    assert sum(m.startswith("WATCHDOG=1") for m in messages) >= 10  # every 0.2 s for 3 s
    files = sorted(tmp_path.glob("rec*.log"))
    assert len(files) >= 2  # rotated
    from gateway.protocol.recording import parse

    logged = [frame for f in files for frame in can.LogReader(str(f))]
    frames = sum(1 for frame in logged if parse(frame) is None)  # the bus' frames, not the gateway's records
    summary = json.loads(proc.stdout)
    assert frames == summary["bus"]["frames_sent"] + summary["bus"]["frames_received"]
    assert len(logged) > frames  # and the records of what it was asked, beside them
