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
    other = runner.invoke(main, ["replay", str(log), "--controller", "pid", "--json"])
    assert same.exit_code == 0 and other.exit_code == 0, same.output + other.output
    s, o = json.loads(same.stdout)["axes"], json.loads(other.stdout)["axes"]
    for name, d in s.items():
        assert d["cycles"] > 900  # 2 s at 500 Hz, less the enabling
        # the same core gives the same commands, to the wire's quantum, unless the log's µs timestamps
        # nudge a crossing by a cycle (then about a tenth of the torque, seen in 1 run of 3)
        assert d["rms_difference"] < 0.3 * d["recorded_torque_rms"]
        assert o[name]["rms_difference"] > 3 * d["rms_difference"]  # another controller asks for other torques
    bad = runner.invoke(main, ["replay", str(log), "--controller", "nope"])
    assert bad.exit_code == 2 and "no [controllers.nope]" in bad.output
