"""The springs' share of the weight (`lashgate bench spring-balance`): the setting reaches the plant
and every controller's model alike; a standing torque beyond a motion's torque swings keeps the
gear on its flank (no time in the gap, no perceptible shock) at the cost of torque, and a motion
stronger than it still crosses; a machine without weight is refused with the reason."""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from gateway.bench.library import Case, run_library
from gateway.bench.metrics import PERCEPTION
from gateway.bench.motions import library
from gateway.bench.scenarios.spring_balance import compared, figures, standing_torque
from gateway.bench.variants import only_axis, with_balance
from gateway.cli import main
from gateway.config import load_preset

CFG = only_axis(load_preset("motion-base-3dof"), "front")
PLAY = CFG.axes["front"].plant.shaft.backlash
MOTIONS = {m.name: m for m in library(PLAY, 0)}


def test_the_setting_reaches_the_plant_and_every_model_that_has_the_weight():
    cfg = with_balance(CFG, 0.85)
    a = cfg.axes["front"]
    assert a.load.gravity.balance == 0.85
    assert a.controller.gravity.balance == 0.85  # the axis' torque inverse
    assert cfg.controllers["torque_inverse"].gravity.balance == 0.85
    assert cfg.controllers["pid"] == CFG.controllers["pid"]  # no weight in its model
    w = a.load.gravity.weight_torque
    assert standing_torque(cfg, "front") == pytest.approx(0.15 * w)
    assert standing_torque(CFG, "front") == pytest.approx(0.0, abs=1e-9)
    assert set(compared(cfg, "front")) == {"pid", "torque_inverse"}


def test_a_standing_torque_beyond_the_swings_keeps_the_gear_on_its_flank_and_a_stronger_motion_still_crosses():
    gentle, strong = Case(MOTIONS["slow-0.2Hz"]), Case(MOTIONS["tones-fast"])
    pid = {"pid": CFG.controllers["pid"]}
    balanced = run_library(CFG, "front", pid, [gentle, strong], workers=1)
    under = run_library(with_balance(CFG, 0.85), "front", pid, [gentle, strong], workers=1)
    b, u = balanced[gentle.name]["pid"], under[gentle.name]["pid"]
    assert b["time_in_gap"] > 0.1 and b["seat_shock_peak"] > PERCEPTION  # balanced, the slow tilt crosses
    assert u["time_in_gap"] == 0.0 and u["seat_shock_peak"] < PERCEPTION  # 66 N·m standing: it never does
    assert u["torque_rms"] > 2.0 * b["torque_rms"]  # the motor holds what the springs no longer carry
    s = under[strong.name]["pid"]
    assert s["time_in_gap"] > 0.1 and s["seat_shock_peak"] > PERCEPTION  # ~200 N·m swings: still crosses
    f = figures(under, balanced, "pid")
    assert f["motions"] == 2 and f["imperceptible"] == 1 and f["worst_motion"] == strong.name
    assert f["torque_rms_over_balanced"] > 1.0


def test_a_machine_without_weight_is_refused_with_the_reason(tmp_path):
    weightless = tmp_path / "weightless.toml"
    weightless.write_text('base = "motion-base-3dof"\n[axis_defaults.load.gravity]\nweight_torque = 0.0\n')
    r = CliRunner().invoke(main, ["bench", "spring-balance", "-c", str(weightless)])
    assert r.exit_code == 2, r.output
    assert "no weight" in r.output and "weight_torque" in r.output
