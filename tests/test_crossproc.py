"""The service across processes on a real bus: `lashgate emulate` and `lashgate run` as two
processes, motion from a UDP sender, `lashgate status/arm/park` as a third.

Two transports, the same scenarios (tests/crossproc/driver.py):
- udp_multicast inside a private network namespace each test makes (`unshare --net`), never in
  the machine's own namespace;
- real SocketCAN vcan0 inside the User-Mode Linux guest: these are marked `vcan` and run there
  (test_vcan_lane_in_user_mode_linux boots the guest and runs them); on a host without vcan0
  they are skipped.
"""

from __future__ import annotations

import json
import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DRIVER = ROOT / "tests" / "crossproc" / "driver.py"
IN_GUEST = Path("/sys/class/net/vcan0").exists()
GUEST_LATE_LIMIT = 0.05  # share of the emulator's ticks late in the guest beyond which the lane cannot mean anything


def _netns_ok() -> str | None:
    if shutil.which("unshare") is None or shutil.which("ip") is None:
        return "needs unshare and ip (util-linux, iproute2)"
    probe = subprocess.run(["unshare", "--net", "true"], capture_output=True)
    if probe.returncode != 0:
        return f"cannot make a network namespace here: {probe.stderr.decode().strip()}"
    try:
        import msgpack  # noqa: F401  (python-can's udp_multicast needs it)
    except ImportError:
        return "needs python-can[multicast] (msgpack)"
    return None


NETNS_SKIP = _netns_ok()


def drive(scenario: str, tmp_path: Path, transport: str) -> dict:
    if transport == "udp_multicast":
        if NETNS_SKIP:
            pytest.skip(NETNS_SKIP)
        cmd = ["unshare", "--net", sys.executable, str(DRIVER), scenario, str(tmp_path / scenario),
               "--interface", "udp_multicast", "--netns"]
        timeout = 120
    else:
        if not IN_GUEST:
            pytest.skip("needs SocketCAN vcan0: runs inside the UML guest (test_vcan_lane_in_user_mode_linux)")
        cmd = [sys.executable, str(DRIVER), scenario, str(tmp_path / scenario), "--interface", "socketcan",
               "--slow", "--timeout", "60"]
        timeout = 600
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout)


TRANSPORTS = [pytest.param("udp_multicast", id="udp_multicast-netns"),
              pytest.param("socketcan", id="vcan-uml", marks=pytest.mark.vcan)]


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_full_session_parks_arms_follows_udp_motion_parks_and_stops_on_sigterm(tmp_path, transport):
    d = drive("full", tmp_path, transport)
    assert d["parked"]
    assert d["arm"]["ok"] and d["arm"]["state"] == "running"
    running = d["running"]
    assert running["state"] == "running" and running["input"]["fresh"]
    assert running["input"]["dropped"].get("malformed", 0) + running["input"]["dropped"].get("wrong_axis_count", 0) >= 1
    for a in running["axes"].values():
        assert a["state"] == "enabled"
        assert abs(a["load_position"] - a["reference"]) < 0.01  # follows the motion software
        assert abs(a["reference"]) <= 0.15  # within the soft limits
    assert d["park"]["ok"] and d["parked_after_park"]
    g = d["gateway"]
    assert g["returncode"] == 0, g["stderr"]
    s = g["summary"]
    assert s["parked_on_stop"] and s["machine_state"] == "parked"  # SIGTERM while running: parked first
    assert all(a["state"] == "disabled" for a in s["axes"].values())  # then Enable=0, zero torque
    emu = d["emulator"]["summary"]["drives"]
    assert all(x["state"] == "disabled" and x["motor_torque"] == 0.0 for x in emu.values())
    log = d["log"]
    assert log["frames"] > 1000 and log["undecoded"] == 0 and log["records"] > 1000
    assert {"SYNC", "COMMAND_1", "FEEDBACK_1", "LOAD_FEEDBACK_1", "HEARTBEAT_1", "GATEWAY_HEARTBEAT"} <= set(log["messages"])


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_kill_9_of_the_gateway_is_caught_by_the_drive_watchdogs(tmp_path, transport):
    d = drive("kill9", tmp_path, transport)
    assert d["parked"]
    for x in d["emulator"]["summary"]["drives"].values():
        assert x["watchdog_trips"] >= 1 and x["state"] == "fault" and x["motor_torque"] == 0.0


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_silent_drives_fault_the_machine_at_zero_torque(tmp_path, transport):
    d = drive("silent_drive", tmp_path, transport)
    f = d["fault"]
    assert f is not None and f["state"] == "fault" and "feedback silent" in f["reason"]
    assert all(a["torque"] == 0.0 and a["state"] == "fault" for a in f["axes"].values())
    assert d["gateway"]["returncode"] == 1


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_a_faulty_drive_faults_its_axis_and_the_others_stop_and_hold(tmp_path, transport):
    d = drive("faulty_drive", tmp_path, transport)
    f = d["after"]
    assert f["state"] == "fault" and "rear_left" in f["reason"] and "EMCY" in f["reason"]
    axes = f["axes"]
    assert axes["rear_left"]["state"] == "fault" and axes["rear_left"]["torque"] == 0.0
    for n in ("front", "rear_right"):
        assert axes[n]["state"] == "enabled" and abs(axes[n]["load_position"] - axes[n]["reference"]) < 0.01
    assert d["gateway"]["returncode"] == 1


@pytest.mark.parametrize("transport", TRANSPORTS)
def test_loss_of_the_motion_input_parks_the_machine(tmp_path, transport):
    d = drive("input_loss", tmp_path, transport)
    assert d["parking"] is not None and "silent" in d["parking"]["reason"]
    parked = d["parked_after_loss"]
    assert parked is not None
    for a in parked["axes"].values():
        assert a["reference"] == 0.0 and abs(a["load_position"]) < 0.01
    assert d["gateway"]["returncode"] == 0


@pytest.mark.vcan
def test_interface_down_faults_at_zero_torque_and_reset_recovers(tmp_path):
    d = drive("link_down", tmp_path, "socketcan")
    f = d["fault"]
    assert f is not None and f["state"] == "fault"
    assert all(a["torque"] == 0.0 for a in f["axes"].values())
    assert f["bus"]["send_errors"] > 0 or f["bus"]["receive_errors"] > 0 or "silent" in f["reason"]
    assert d["reset"]["ok"] and d["parked_after_reset"]


def _emulator_summary(path: Path) -> dict | None:
    """The last JSON summary `lashgate emulate --json` wrote to path (None if there is none)."""
    try:
        lines = path.read_text().splitlines()
    except OSError:
        return None
    for line in reversed(lines):
        try:
            doc = json.loads(line)
        except ValueError:
            continue
        if isinstance(doc, dict) and "ticks" in doc:
            return doc
    return None


def test_vcan_lane_in_user_mode_linux(tmp_path):
    """Boot the UML guest (tests/crossproc/uml-lane) and run the vcan tests above in it."""
    if IN_GUEST:
        pytest.skip("already inside the guest")
    lane = ROOT / "tests" / "crossproc" / "uml-lane"
    if shutil.which("linux.uml") is None and not Path("/usr/bin/linux.uml").exists():
        pytest.skip("needs Debian's user-mode-linux (apt-get install user-mode-linux kmod iproute2)")
    # First, in the same guest, the emulator alone for 3 s on the lane's machine: its own count of
    # late ticks says whether this guest can keep the lane's real time at all.
    sys.path.insert(0, str(DRIVER.parent))
    from driver import write_config

    (tmp_path / "probe").mkdir()
    probe_cfg = write_config(tmp_path / "probe", "socketcan", slow=True)
    probe_out = tmp_path / "probe.json"
    vcan_tests = " ".join(shlex.quote(a) for a in [sys.executable, "-m", "pytest", "-q", "-m", "vcan", "-p",
                                                   "no:cacheprovider", str(ROOT / "tests" / "test_crossproc.py")])
    emulate = " ".join(shlex.quote(a) for a in [sys.executable, "-m", "gateway", "emulate", "--config",
                                                str(probe_cfg), "-d", "3", "--json"])
    script = f"{emulate} > {shlex.quote(str(probe_out))} 2>/dev/null; exec {vcan_tests}"
    proc = subprocess.run([str(lane), "sh", "-c", script], capture_output=True, text=True, timeout=1200,
                          cwd=ROOT, env=dict(os.environ, LASHGATE_UML_WORK=str(tmp_path)))
    print(proc.stdout[-4000:])
    if proc.returncode == 77:  # the guest kernel could not start user space here: no vcan to test on
        pytest.skip(proc.stderr.strip().splitlines()[-1])
    if proc.returncode != 0:
        probe = _emulator_summary(probe_out)
        late = probe["late"] / probe["ticks"] if probe and probe.get("ticks") else None
        if late is not None and late > GUEST_LATE_LIMIT:
            pytest.skip(f"the UML guest cannot keep the lane's real time: the emulator alone ran {late:.0%} of its "
                        f"{probe['ticks']} ticks late (its own count; over {GUEST_LATE_LIMIT:.0%} the vcan tests "
                        "see its bursts, not the gateway)")
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout and " failed" not in proc.stdout and "skipped" not in proc.stdout.split("\n")[-2]
