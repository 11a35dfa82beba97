"""lashgate replay: a recorded session re-run offline through the gateway core."""

from __future__ import annotations

import json
import subprocess
import sys

from click.testing import CliRunner

from gateway.cli import main


def test_replay_reproduces_the_recorded_commands_and_shows_another_controllers(tmp_path):
    log = tmp_path / "session.log"
    proc = subprocess.run([sys.executable, "-m", "gateway", "run", "-d", "2", "--log", str(log)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    runner = CliRunner()
    same = runner.invoke(main, ["replay", str(log), "--json"])
    other = runner.invoke(main, ["replay", str(log), "--controller", "linuxcnc", "--json"])
    assert same.exit_code == 0 and other.exit_code == 0, same.output + other.output
    s, o = json.loads(same.stdout)["axes"], json.loads(other.stdout)["axes"]
    for name, d in s.items():
        assert d["cycles"] > 900  # 2 s at 500 Hz, less the enabling
        # the same core gives the same commands, to the wire's quantum, unless the log's µs timestamps
        # nudge a crossing by a cycle (then about a tenth of the torque, seen in 1 run of 3)
        assert d["rms_difference"] < 0.3 * d["recorded_torque_rms"]
        # another controller asks for other torques: LinuxCNC's play compensation, by 100 to 150 N·m rms
        # (PID by 15 to 40 only: it holds in its integral the static torque the inverse feeds forward)
        assert o[name]["rms_difference"] > 3 * d["rms_difference"]
    bad = runner.invoke(main, ["replay", str(log), "--controller", "nope"])
    assert bad.exit_code == 2 and "no [controllers.nope]" in bad.output


def _recorded(tmp_path, extra_args=(), name="session.log", config=None):
    log = tmp_path / name
    args = [sys.executable, "-m", "gateway", "run", "-d", "2", "--log", str(log), *extra_args]
    if config is not None:
        args += ["-c", str(config)]
    proc = subprocess.run(args, capture_output=True, text=True, timeout=90)
    assert proc.returncode == 0, proc.stderr
    return log


def test_a_candump_capture_that_begins_before_the_first_sync_replays_from_it(tmp_path):
    """A capture taken on the bus starts with the drives' heartbeats seconds before the gateway's
    first SYNC: replay counts time from that SYNC, so the commands come back as from the gateway's
    own log."""
    import can

    log = _recorded(tmp_path)
    frames = list(can.LogReader(str(log)))
    first = frames[0].timestamp
    early = [can.Message(timestamp=first - 3.0 + 0.1 * k, arbitration_id=0x701, data=b"\x05", channel="lashgate")
             for k in range(30)]  # node 1's heartbeats, 3 s before
    capture = tmp_path / "capture.log"
    with can.Logger(str(capture)) as out:
        for f in early + frames:
            out(f)
    r = CliRunner().invoke(main, ["replay", str(capture), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["skipped_before_sync_s"] > 2.9 and doc["references"] == "recorded"
    for d in doc["axes"].values():  # counted from the first frame it was 20x the recorded torque
        assert d["rms_difference"] < 0.3 * d["recorded_torque_rms"], d  # the µs timestamps: see above


def test_a_parked_service_session_replays_the_references_it_was_given_not_the_cue(tmp_path):
    """The service parks (it follows no cue): its recording holds the park references, and the
    replay follows them; the same frames against the built-in cue would be nonsense."""
    import can

    from gateway.config import load_preset
    from gateway.motion import MotionCue
    from gateway.runners.replay import replay

    cfg_path = tmp_path / "m.toml"
    cfg_path.write_text(f'base = "motion-base-3dof"\n[bus]\nchannel = "replay-svc"\n[input]\nport = 47041\n'
                        f'status_socket = "{tmp_path / "s.sock"}"\n')
    log = _recorded(tmp_path, ("--json",), config=cfg_path)
    frames = list(can.LogReader(str(log)))
    cfg = load_preset("motion-base-3dof")
    done = replay(cfg, frames)
    assert done.references == "recorded" and done.machine_states[:2] == ["parking", "parked"]
    with_cue = replay(cfg, frames, MotionCue(cfg))
    for name, a in done.axes.items():
        d, wrong = a.difference(), with_cue.axes[name].difference()
        assert d["cycles"] > 500 and d["rms_difference"] < 1.0, d
        assert wrong["rms_difference"] > 20 * max(d["rms_difference"], 0.05), wrong
