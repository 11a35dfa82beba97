"""Configuration: the presets load, and every kind of error names file, key and expectation."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from click.testing import CliRunner

from gateway.cli import main
from gateway.config import ConfigError, load_config, load_preset
from gateway.resources import preset_names

ROOT = Path(__file__).resolve().parents[1]
PRESET = (ROOT / "config" / "motion-base-3dof.toml").read_text()


def write(tmp_path, text, name="machine.toml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_every_preset_loads():
    assert set(preset_names()) >= {"motion-base-3dof", "tue-dct-2006", "ensica-bench"}
    for name in preset_names():
        cfg = load_preset(name)
        assert cfg.axes


def test_default_machine_is_three_spring_balanced_axes_with_quarter_degree_play():
    cfg = load_preset("motion-base-3dof")
    assert len(cfg.axes) == 3
    for ax in cfg.axes.values():
        assert ax.plant.shaft.backlash == pytest.approx(0.25 * 3.141592653589793 / 180, rel=1e-4)
        assert ax.drive.gear_ratio == 204.0 and ax.load.gravity.balance == 1.0


def test_tue_preset_holds_the_tue_reports_parameters_exactly():
    ax = load_preset("tue-dct-2006").axes["motor"]
    p = ax.plant
    assert (p.motor_inertia, p.load_inertia, p.motor_viscous, p.load_viscous) == (0.4, 5.6, 0.1, 1.0)
    assert (p.shaft.stiffness, p.shaft.damping, p.shaft.backlash) == (3300.0, 1.0, 0.1)
    assert (ax.drive.delay, ax.drive.lag) == (0.004, 0.006)


def controller_is(value: str):
    """An edit of the preset: the axes' controller written as `value`."""
    return lambda s: s.replace('controller = "torque_inverse"', f"controller = {value}")


@pytest.mark.parametrize("edit, key, expected", [
    (lambda s: s.replace("stiffness = 40000.0", "stiffness = -3.0", 1), "axis.front.plant.shaft.stiffness", "> 0"),
    (lambda s: s.replace("stiffness = 40000.0", 'stiffness = "stiff"', 1), "axis.front.plant.shaft.stiffness", "a number in N·m/rad"),
    # a bad value in a named controller is reported where it is written, not at an axis that names it
    (lambda s: s.replace("max_torque_frequency = 15.88", "max_torque_frequency = -3.0"),
     "controllers.torque_inverse.max_torque_frequency", ">= 0"),
    (lambda s: s.replace('model = "physical"', 'model = "rubber"'), "axis.front.plant.shaft.model", "one of 'dead_zone'"),
    (controller_is('{type = "pid", kp = 1.0, kpp = 1.0}'), "axis.front.controller.kpp", "unknown key"),
    (controller_is('{type = "lqr"}'), "axis.front.controller.type", "one of 'pid', 'pi_speed'"),
    (controller_is('"nope"'), "axis.front.controller", "no [controllers.nope]"),
    (controller_is('{base = "nope", play = 0.001}'), "axis.front.controller.base", "no [controllers.nope]"),
    (controller_is('{base = 3}'), "axis.front.controller.base", "expected the name of a [controllers.NAME]"),
    (controller_is('{base = "torque_inverse", bandd = 1.0}'), "axis.front.controller.bandd", "unknown key"),
    (lambda s: s.replace("[axis.front]\nnode = 1", "[axis.front]\nnode = 1\n[axis.front.model]\nmotor_inertia = 40.0\n"
                         "load_inertia = 15.0\nstiffness = -1.0"), "axis.front.model.stiffness", "> 0"),
    (lambda s: s.replace("load_inertia = 15.0", "load_inertia = 1e-4", 1), "physics_hz",
     "cannot follow the end stops' damping of axis front"),
    # soft limits the wrong way round are named as such, not as a cue outside "[0.24, -0.24]"
    (lambda s: s.replace("soft_min = -0.24\nsoft_max = 0.24", "soft_min = 0.24\nsoft_max = -0.24"),
     "axis.front.motion.soft_max", "more than soft_min 0.24"),
    (lambda s: s.replace("node = 2", "node = 1"), "axis.rear_left.node", "already used"),
    (lambda s: s.replace("node = 3", "node = 9"), "axis.rear_right.node", "from 1 to 6 on the native profile"),
    (lambda s: s.replace("max_torque = 1200.0", "max_torque = 2000.0"), "axis.front.limits.max_torque", "peak_torque"),
    (lambda s: s.replace("peak_torque = 1285.0", "peak_torque = 2000.0"), "axis.front.drive.peak_torque", "3.2767 x rated"),
    (lambda s: s.replace("feedback_timeout = 0.02", "feedback_timeout = 0.001"), "axis.front.watchdog.feedback_timeout", "two cycles"),
    (lambda s: s.replace("rated_torque = 514.0\n", ""), "axis.front.drive.rated_torque", "missing"),
    (lambda s: s.replace("cycle_hz = 500.0", "cycle_hz = nan"), "cycle_hz", "finite"),
    (lambda s: s.replace("motor_counts_per_rev = 4096", "motor_counts_per_rev = 4096.5"), "axis.front.encoder.motor_counts_per_rev", "whole number"),
    # numbers no machine has, which the models built from them would overflow on (a gear ratio of
    # 1e308 gave the motor encoder a quantum of 0 at the output: a ZeroDivisionError in the emulator)
    (lambda s: s.replace("gear_ratio = 204.0", "gear_ratio = 1e308", 1), "axis.front.drive.gear_ratio", "magnitude <= 1e+09"),
    (lambda s: s.replace("spring_rate = ", "spring_rate = 1e10 #", 1), "axis.front.load.gravity.spring_rate", "magnitude <= 1e+09"),
    (lambda s: s.replace("motor_counts_per_rev = 4096", "motor_counts_per_rev = 4294967297"),
     "axis.front.encoder.motor_counts_per_rev", "magnitude <= 4294967296"),
])
def test_config_errors_name_the_file_the_key_and_what_was_expected(tmp_path, edit, key, expected):
    path = write(tmp_path, edit(PRESET))
    with pytest.raises(ConfigError) as err:
        load_config(path)
    assert err.value.key == key
    assert str(path) in str(err.value) and expected in str(err.value)


def test_broken_toml_and_missing_files_are_config_errors(tmp_path):
    with pytest.raises(ConfigError, match="not valid TOML"):
        load_config(write(tmp_path, "name = [unterminated"))
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "absent.toml")
    with pytest.raises(ConfigError, match="at least one"):
        load_config(write(tmp_path, 'name = "empty"\n[axis]\n'))


def test_config_check_cli_exit_codes(tmp_path):
    runner = CliRunner()
    ok = runner.invoke(main, ["config", "check", str(ROOT / "config" / "motion-base-3dof.toml")])
    assert ok.exit_code == 0, ok.output
    assert "worst case 53.8 %" in ok.output
    bad = runner.invoke(main, ["config", "check", str(write(tmp_path, PRESET.replace("[controllers.torque_inverse.loop]\nkp = 22640.0", "[controllers.torque_inverse.loop]\nkp = -1.0")))])
    assert bad.exit_code == 2
    assert "controllers.torque_inverse.loop.kp" in bad.output  # where it is written
    over = runner.invoke(main, ["config", "check", "--json", str(write(tmp_path, PRESET.replace("cycle_hz = 500.0", "cycle_hz = 1000.0")))])
    assert over.exit_code == 2 and "over bus.load_limit 70 %: lower cycle_hz to 651 Hz" in over.output  # as in run
    human = runner.invoke(main, ["config", "check", str(tmp_path / "machine.toml")])  # the same file, for people
    assert human.exit_code == 2 and ": ok:" not in human.output and "over its bus budget" in human.output
    missing = runner.invoke(main, ["run", "--config", "no-such-machine"])
    assert missing.exit_code == 2 and "not a preset" in missing.output


def test_usage_errors_exit_2():
    proc = subprocess.run([sys.executable, "-m", "gateway", "run", "--duration", "-1"], capture_output=True, text=True)
    assert proc.returncode == 2 and "--duration" in proc.stderr


def test_busload_shows_the_frames_of_a_cycle_and_the_rate_that_fits(tmp_path):
    runner = CliRunner()
    r = runner.invoke(main, ["busload", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert len(doc["per_cycle"]) == 1 + 3 * 3  # SYNC, and COMMAND, FEEDBACK, LOAD_FEEDBACK per axis
    assert doc["bits_per_cycle_worst"] == sum(f["bits_worst"] for f in doc["per_cycle"]) == 1070
    assert round(doc["load_worst"] * 100, 1) == 53.8 and round(doc["max_cycle_hz_within_limit"]) == 651
    over = runner.invoke(main, ["busload", "--config", str(write(tmp_path, PRESET.replace(
        "cycle_hz = 500.0", "cycle_hz = 1000.0")))])
    assert over.exit_code == 2 and "OVER the limit" in over.output


def test_an_axis_model_the_gateway_believes_can_be_written(tmp_path):
    path = write(tmp_path, PRESET.replace("[axis.front]\nnode = 1", "[axis.front]\nnode = 1\n[axis.front.model]\n"
                                          "motor_inertia = 40.0\nload_inertia = 15.0\nstiffness = 4.2e4\nbacklash = 5e-3"))
    cfg = load_config(path)
    assert (cfg.axes["front"].model.stiffness, cfg.axes["front"].model.backlash) == (4.2e4, 5e-3)
    assert cfg.axes["rear_left"].model.stiffness == cfg.axes["rear_left"].plant.shaft.stiffness
