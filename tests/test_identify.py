"""lashgate identify: the guarded routine against the emulator with a known play."""

from __future__ import annotations

import dataclasses
import json
import tomllib

import pytest
from click.testing import CliRunner

from emulator.core import EmulatorCore
from emulator.faults import FaultInjector, parse_fault
from gateway.axis import AxisState
from gateway.bench.scenarios.identify import plant_off
from gateway.bench.variants import map_axes, with_shaft
from gateway.cli import main
from gateway.config import load_preset
from gateway.identify.estimate import IdentificationError
from gateway.identify.excitation import ExcitationSettings
from gateway.identify.routine import Identification, IdentifyRefused, IdentifySettings
from gateway.protocol import TorqueCommand
from gateway.runners.lockstep import LockStep

CFG = load_preset("motion-base-3dof")
NOMINAL = CFG.axes["front"].plant.shaft.backlash


def identified(cfg, faults=(), truth=None, settings=IdentifySettings()):
    """The routine on `cfg` (what the gateway believes) against an emulator of `truth` (default: cfg)."""
    idn = Identification(cfg, "front", settings)
    em_cfg = idn.cfg
    if truth is not None:
        a = em_cfg.axes["front"]
        em_cfg = dataclasses.replace(em_cfg, axes={"front": dataclasses.replace(a, plant=truth.axes["front"].plant)})
    em = EmulatorCore(em_cfg)
    period = 1.0 / cfg.cycle_hz
    runner = LockStep()
    runner.add(idn, period)
    runner.add(FaultInjector(em, [parse_fault(f) for f in faults]) if faults else em, period, phase=period / 2)
    commands = []
    runner.trace = lambda t, s, f: commands.append(idn.gateway.codec.decode(f)) if s == 0 and f.arbitration_id == 0x201 else None
    runner.run_until(idn.settings.excitation.duration + 2.0)
    return idn, em, [c for c in commands if isinstance(c, TorqueCommand)]


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_the_load_encoder_play_comes_within_2_percent_of_a_known_play(factor):
    idn, em, commands = identified(with_shaft(CFG, backlash=NOMINAL * factor))
    assert idn.done and idn.aborted is None
    play = idn.result()["load_encoder"]["play"]
    assert play == pytest.approx(NOMINAL * factor, rel=0.02)
    limit = 0.25 * CFG.axes["front"].limits.max_torque
    assert max(abs(c.torque) for c in commands) <= limit + 0.06
    assert not commands[-1].enable and commands[-1].torque == 0.0  # disabled at the end
    assert em.drives[1].motor_torque == 0.0


def _plant(cfg, **changes):
    return map_axes(cfg, lambda a: dataclasses.replace(a, plant=dataclasses.replace(a.plant, **changes)))


def _no_load_encoder(cfg):
    return map_axes(cfg, lambda a: dataclasses.replace(a, encoder=dataclasses.replace(a.encoder, load_counts_per_rev=0)))


P = CFG.axes["front"].plant
UNLIKE_THE_MODEL = {  # the emulator's plant; the gateway believes the preset's
    "half the play, stiffness -20 %, inertias +20 %": lambda: plant_off(with_shaft(CFG, backlash=NOMINAL / 2), 0.8, 1.2),
    "twice the play, load friction x3": lambda: _plant(with_shaft(CFG, backlash=2 * NOMINAL), load_coulomb=3 * P.load_coulomb),
    "the play, motor friction x2, load friction x0.3": lambda: _plant(CFG, motor_coulomb=2 * P.motor_coulomb,
                                                                     load_coulomb=0.3 * P.load_coulomb),
}


@pytest.mark.parametrize("case", list(UNLIKE_THE_MODEL))
def test_the_motor_side_play_comes_within_5_percent_on_plants_unlike_the_model(case):
    """No load encoder: the motor's travel from rest on one flank to where the loop's torque rises on
    the other is the play, whatever the motor's inertia and friction (neither enters)."""
    truth = UNLIKE_THE_MODEL[case]()
    idn, _, _ = identified(_no_load_encoder(CFG), truth=truth)
    assert idn.done and idn.aborted is None
    result = idn.result()
    assert "load_encoder" not in result
    motor = result["motor_side"]
    assert motor["crossings"] >= 5
    assert motor["play"] == pytest.approx(truth.axes["front"].plant.shaft.backlash, rel=0.05)


def test_the_load_encoder_play_holds_where_the_motor_model_is_off():
    """The twist while pushing comes from the torque the motor side measured, not from the motor's
    model: a motor with twice the configured friction does not move the load-encoder play."""
    truth = _plant(CFG, motor_coulomb=2 * P.motor_coulomb)
    idn, _, _ = identified(CFG, truth=truth)
    assert idn.result()["load_encoder"]["play"] == pytest.approx(NOMINAL, rel=0.02)


@pytest.mark.parametrize("factor", [0.3, 2.0, 3.0])
def test_the_load_s_friction_comes_within_10_percent_of_a_plant_unlike_the_model(factor):
    """The step of the loop's torque where a stroke meets the flank is the load's friction at the
    strokes' speed: less the model's viscous friction there, its Coulomb friction. Three times the
    model's friction holds the load while the torque builds up: the rise is slow, and the gap's
    level must be taken before its foot (on it, the step read 37 % low). The fragment sets it in
    the controller's model."""
    from gateway.identify.fragment import fragment

    p = CFG.axes["front"].plant
    truth = map_axes(CFG, lambda a: dataclasses.replace(a, plant=dataclasses.replace(
        a.plant, load_coulomb=factor * p.load_coulomb)))
    idn, _, _ = identified(CFG, truth=truth)
    result = idn.result()
    assert result["motor_side"]["load_coulomb"] == pytest.approx(factor * p.load_coulomb, rel=0.1)
    model = tomllib.loads(fragment("front", result, "test", "now", CFG))["axis"]["front"]["controller"]["model"]
    assert model["load_coulomb"] == pytest.approx(result["motor_side"]["load_coulomb"], rel=1e-3)


def test_the_inertias_and_stiffness_come_within_5_percent_of_a_plant_unlike_the_model():
    """Every term of the sine's torque balance through the same low-pass (so filtering biases none)
    and the positions taken one cycle old: the model the fragment then sets is the plant's."""
    truth = plant_off(CFG, 0.8, 1.2)
    idn, _, _ = identified(CFG, truth=truth)
    result, plant = idn.result(), truth.axes["front"].plant
    assert result["inertia"]["motor_inertia"] == pytest.approx(plant.motor_inertia, rel=0.05)
    assert result["inertia"]["load_inertia"] == pytest.approx(plant.load_inertia, rel=0.05)
    assert result["load_encoder"]["stiffness"] == pytest.approx(plant.shaft.stiffness, rel=0.05)


def test_without_a_load_encoder_the_fragment_sets_the_play_and_the_load_s_friction_and_no_mechanics():
    from gateway.identify.fragment import fragment

    cfg = _no_load_encoder(CFG)
    idn, _, _ = identified(cfg)
    frag = tomllib.loads(fragment("front", idn.result(), "test", "now", cfg))
    own = frag["axis"]["front"]["controller"]
    assert own["base"] == "torque_inverse" and own["play"] == pytest.approx(NOMINAL, rel=0.05)
    assert set(own["model"]) == {"load_coulomb"} and "controllers" not in frag  # no inertias, no stiffness
    assert own["model"]["load_coulomb"] == pytest.approx(cfg.axes["front"].plant.load_coulomb, rel=0.1)
    believed = frag["axis"]["front"]["model"]  # the cross-check's: the measured play, the configured mechanics
    assert believed["backlash"] == own["play"] and believed["motor_inertia"] == cfg.axes["front"].model.motor_inertia


def test_strokes_that_never_reach_the_other_flank_are_refused_with_the_reason():
    """Strokes of ±2 mrad cannot cross a 4.4 mrad play: no play is made up, the error says what to change."""
    short = IdentifySettings(ExcitationSettings(amplitude=0.002))
    idn, _, _ = identified(_no_load_encoder(CFG), settings=short)
    assert idn.done and idn.aborted is None
    with pytest.raises(IdentificationError, match="larger --amplitude"):
        idn.result()


def test_an_excitation_that_cannot_start_and_stop_within_its_stroke_is_a_usage_error():
    with pytest.raises(ValueError, match="cannot start and stop"):
        ExcitationSettings(amplitude=0.001, speed=0.02)
    r = CliRunner().invoke(main, ["identify", "--axis", "front", "--amplitude", "0.001", "--speed", "0.02"])
    assert r.exit_code == 2 and "cannot start and stop" in r.output


def test_a_fault_during_the_routine_aborts_it_at_zero_torque():
    idn, em, commands = identified(CFG, faults=["drive_fault:axis=front@3"])
    assert idn.aborted and "EMCY" in idn.aborted
    assert idn.axis.state == AxisState.FAULT and commands[-1].torque == 0.0 and not commands[-1].enable


def test_the_routine_refuses_what_it_cannot_guard():
    with pytest.raises(IdentifyRefused, match="no axis"):
        Identification(CFG, "nose")
    with pytest.raises(IdentifyRefused, match="max-torque"):
        Identification(CFG, "front", IdentifySettings(max_torque=1e6))
    with pytest.raises(IdentifyRefused, match="speed loop"):
        Identification(load_preset("tue-dct-2006"), "motor")


def test_identify_writes_a_fragment_that_reads_as_toml(tmp_path):
    out = tmp_path / "front.toml"
    r = CliRunner().invoke(main, ["identify", "--axis", "front", "-o", str(out), "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    frag = tomllib.loads(out.read_text())
    measured = doc["load_encoder"]["play"]
    assert doc["load_encoder"]["play"] == pytest.approx(NOMINAL, rel=0.02)
    assert set(frag) == {"axis"} and set(frag["axis"]) == {"front"}  # the measured axis' own, nothing shared
    assert frag["axis"]["front"]["controller"]["play"] == pytest.approx(measured, rel=1e-3)
    assert "plant" not in frag["axis"]["front"]  # the gateway's belief, not the emulator's plant


def test_an_identify_fragment_appended_to_the_machine_changes_its_compensators(tmp_path):
    """The fragment sets what the axis' controller assumes: a machine file made of the preset and
    the fragment of a front gearbox with twice the play has a front compensator told twice the play,
    tuned as before, and rear axes that keep theirs."""
    from gateway.config import load_config
    from gateway.identify.fragment import fragment

    result = {"load_encoder": {"play": 2 * NOMINAL, "stiffness": 4e4},
              "motor_side": {"play": NOMINAL, "crossings": 3, "load_coulomb": 1.25},
              "inertia": {"motor_inertia": 40.0, "load_inertia": 15.0}}
    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof"\n' + fragment("front", result, "test", "now", CFG))
    cfg = load_config(path)
    front, shared = cfg.axes["front"].controller, CFG.controllers["torque_inverse"]
    assert front.play == pytest.approx(2 * NOMINAL, rel=1e-3)
    assert (front.band, front.crossing_time, front.loop) == (shared.band, shared.crossing_time, shared.loop)
    assert cfg.axes["rear_left"].controller == shared and cfg.controllers["torque_inverse"] == shared
    model = front.model
    assert (model.motor_inertia, model.load_inertia, model.stiffness) == (40.0, 15.0, 4e4)  # the measured model
    assert model.load_coulomb == 1.25  # the load's friction measured on the motor side
    assert model.motor_coulomb == shared.model.motor_coulomb and model.load_viscous == shared.model.load_viscous
    assert cfg.axes["front"].model.backlash == pytest.approx(2 * NOMINAL, rel=1e-3)  # the cross-check's belief
    assert cfg.axes["rear_left"].model.backlash == pytest.approx(NOMINAL)
    checked = json.loads(CliRunner().invoke(main, ["config", "check", "--json", str(path)]).stdout)["axes"]
    assert checked["front"]["controller_table"] == "axis.front.controller"
    assert checked["front"]["compensator_play_rad"] == pytest.approx(2 * NOMINAL, rel=1e-3)
    assert checked["rear_left"]["controller_table"] == "controllers.torque_inverse"
    assert cfg.axes["front"].plant.shaft.backlash == pytest.approx(NOMINAL)  # the emulator's plant untouched
    r = CliRunner().invoke(main, ["identify", "--axis", "front", "--max-torque", "5"])
    assert r.exit_code == 1 and "max-torque too small" in r.output


def test_the_identify_report_reads_as_a_table():
    """`lashgate bench identify` without --json prints one row per run and a line per summary."""
    from gateway.bench.scenarios import identify
    from gateway.bench.scenarios.ensica import balanced_axis

    _, m = identify._one(balanced_axis(), "torque_inverse", "load", 3.0)
    m["kept_configured"] = False
    run = {"controller": "torque_inverse", "plant": "backlash", "sensor": "load", "play_factor": 1.0,
           "mismatch": "nominal", "duration": identify.DURATION, "metrics": m}
    held = dict(run, motion="tones-s1", held_out=True)
    summary = {"torque_inverse/load": {"worst_estimate_error": m["estimate_error"], "all_within_tolerance": True},
               "torque_inverse/load, held-out motions": {"worst_estimate_error": None, "median_estimate_error": None,
                                                         "kept_configured_play": 0, "runs": 1}}
    text = identify._text({"runs": [run, held], "summary": summary})
    assert "bench cue" in text and "tones-s1" in text
    assert f"{m['estimate_error']:+.1%}" in text
    assert "learnt on none of 1 runs" in text
