"""The bench's case library, its seat-referred shock and `lashgate tune`: motions that start at
rest inside the stroke with consistent derivatives, other seeds giving other motions, a shock
metric that cannot miss an impact between two samples, results that do not depend on the number
of processes, and a tune whose fragment loads onto the machine."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest
from click.testing import CliRunner

from gateway.bench.library import MISMATCHES, Case, cases, run_library
from gateway.bench.metrics import PERCEPTION, seat_shock
from gateway.bench.motions import GRID, library
from gateway.bench.simulate import AxisTrace
from gateway.cli import main
from gateway.config import load_config, load_preset

CFG = load_preset("motion-base-3dof")
PLAY = CFG.axes["front"].plant.shaft.backlash
STROKE = CFG.axes["front"].motion.soft_max


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_every_motion_starts_at_rest_fits_the_stroke_and_has_its_own_derivatives(seed):
    for m in library(PLAY, seed):
        assert abs(m.position[0]) < 1e-9 and abs(m.velocity[0]) < 1e-9, m.name
        assert m.peak_position < STROKE, m.name
        v = np.gradient(m.position, GRID)
        a = np.gradient(m.velocity, GRID)
        scale_v, scale_a = np.max(np.abs(m.velocity)), np.max(np.abs(m.acceleration))
        assert np.max(np.abs(v - m.velocity)[2:-2]) < 0.01 * scale_v, m.name
        assert np.max(np.abs(a - m.acceleration)[2:-2]) < 0.05 * scale_a, m.name


def test_another_seed_draws_other_motions_of_every_family_and_the_same_seed_the_same():
    a, b = library(PLAY, 1), library(PLAY, 2)
    assert {m.family for m in a} == {m.family for m in library(PLAY, 0)}
    assert all(not np.array_equal(x.position, y.position) for x, y in zip(a, b))
    assert all(np.array_equal(x.position, y.position) for x, y in zip(a, library(PLAY, 1)))


def _pace(m) -> float:
    """How fast a motion is: rms acceleration over rms speed, rad/s."""
    return float(np.sqrt(np.mean(m.acceleration ** 2) / np.mean(m.velocity ** 2)))


def test_the_canonical_library_spans_what_other_seeds_draw():
    """A tuning is judged on other seeds' motions: the canonical library it is tuned on reaches,
    in every family, the pace (and for turbulence the strength) of 90 % of those draws. (A tuning
    with the fast motions of a family left out gave up the fade that protects them, and lost
    to PID on held-out fast tones and strong turbulence; the slow end has a family of its own.)"""
    drawn: dict[str, list] = {}
    for seed in range(1, 41):
        for m in library(PLAY, seed):
            drawn.setdefault(m.family, []).append(m)
    canonical: dict[str, list] = {}
    for m in library(PLAY, 0):
        canonical.setdefault(m.family, []).append(m)
    assert set(canonical) == set(drawn)
    for family, motions in drawn.items():
        paces = [_pace(m) for m in motions]
        mine = [_pace(m) for m in canonical[family]]
        assert max(mine) >= np.percentile(paces, 90), family
    strength = [float(np.sqrt(np.mean(m.acceleration ** 2))) for m in drawn["turbulence"]]
    assert max(float(np.sqrt(np.mean(m.acceleration ** 2))) for m in canonical["turbulence"]) >= np.percentile(strength, 90)


def test_the_canonical_library_holds_the_tiny_motions_corner():
    """A tiny motion's offset crosses the play and the shaft's twist under the torque it asks, and
    both grow with its size and its pace: the canonical library holds one as strong (rms
    acceleration) and as fast as any draw's. (Seed 12 drew 3 plays at 3.83 Hz, beyond every tiny
    motion the tuning had seen, and there the inverse lost to PID on all three figures.)"""
    def strength(m):
        return float(np.sqrt(np.mean(m.acceleration ** 2)))
    drawn = [m for seed in range(1, 41) for m in library(PLAY, seed) if m.family == "tiny"]
    canonical = [m for m in library(PLAY, 0) if m.family == "tiny"]
    assert max(map(strength, canonical)) >= max(map(strength, drawn))
    assert max(map(_pace, canonical)) >= max(map(_pace, drawn))


def test_the_mismatch_grid_changes_the_plant_and_never_the_controllers_model():
    case = next(c for c in cases(PLAY) if c.plant is not None and c.plant.name == "stiffness -30%")
    machine = case.machine(CFG)
    assert machine.axes["front"].plant.shaft.stiffness == pytest.approx(0.7 * CFG.axes["front"].plant.shaft.stiffness)
    assert machine.axes["front"].controller == CFG.axes["front"].controller
    assert len(cases(PLAY)) == len(library(PLAY)) + 2 * len(MISMATCHES)


def test_the_cabin_mismatch_leaves_the_springs_as_they_were_set_and_changes_no_model():
    """A cabin 10 kg per crank heavier (a heavier pilot): its weight torque up by m·g·r on the crank
    radius (the seat's lever), the springs' force (the share they carry times the weight) as it was
    set, every controller's model nominal."""
    case = next(c for c in cases(PLAY) if c.plant is not None and c.plant.name == "cabin +10 kg")
    heavy = case.machine(CFG)
    g0, g1 = CFG.axes["front"].load.gravity, heavy.axes["front"].load.gravity
    assert g1.weight_torque == pytest.approx(g0.weight_torque + 10.0 * 9.81 * CFG.axes["front"].load.seat_radius)
    assert g1.weight_torque == pytest.approx(g0.weight_torque * 160.0 / 150.0, rel=1e-3)  # 150 kg per crank
    assert g1.balance * g1.weight_torque == pytest.approx(g0.balance * g0.weight_torque)
    assert heavy.axes["front"].controller == CFG.axes["front"].controller


def _trace(omega_l: np.ndarray, radius: float = 0.3) -> AxisTrace:
    t = np.arange(len(omega_l)) * 0.002
    return AxisTrace({"t": t, "omega_l": omega_l}, [], False, 0.0, radius)


def test_seat_shock_sees_an_impact_between_two_samples_and_is_zero_against_itself():
    calm = np.linspace(0.0, 0.1, 50)
    hit = calm.copy()
    hit[30:] += 0.004  # the load's speed jumped by 4 mrad/s between two samples 2 ms apart
    m = seat_shock(_trace(hit), _trace(calm), start=0.0)
    assert m["seat_shock_peak"] == pytest.approx(0.3 * 0.004 / 0.002, rel=1e-9)  # 0.6 m/s² at the seat
    assert m["seat_perceptible_s"] == pytest.approx(0.002)
    assert seat_shock(_trace(calm), _trace(calm), start=0.0)["seat_shock_peak"] == 0.0
    assert PERCEPTION == 0.035


def test_the_library_s_results_do_not_depend_on_the_number_of_processes():
    from gateway.bench.variants import only_axis

    cfg = only_axis(CFG, "front")
    few = [Case(m) for m in library(PLAY)[:2]]
    controllers = {"pid": cfg.controllers["pid"], "torque_inverse": cfg.controllers["torque_inverse"]}
    one = run_library(cfg, "front", controllers, few, workers=1)
    two = run_library(cfg, "front", controllers, few, workers=2)
    assert one == two
    assert one["bench-cue"]["torque_inverse"]["seat_shock_peak"] < one["bench-cue"]["pid"]["seat_shock_peak"]


def test_a_tune_is_repeatable_and_its_fragment_loads_onto_the_machine(tmp_path):
    from gateway.tuning.tune import tune

    train, held = [Case(library(PLAY)[0])], [Case(library(PLAY, 1)[0])]
    runs = [tune(CFG, "front", budget=2, seed=3, workers=2, train=train, held=held) for _ in range(2)]
    assert runs[0]["tuned"] == runs[1]["tuned"] and runs[0]["training"] == runs[1]["training"]
    r = runs[0]
    assert r["training"]["cost_tuned"] <= r["training"]["cost_default"]
    assert set(r["held_out"]["summary"]) == {"pid", "default", "tuned"}
    frag = tomllib.loads(r["fragment"])
    assert set(frag["controllers"]["torque_inverse"]) == {p["name"] for p in r["space"]}
    path = tmp_path / "tuned.toml"
    path.write_text('base = "motion-base-3dof"\n' + r["fragment"])
    tuned = load_config(path)
    for name, value in r["tuned"].items():
        assert getattr(tuned.axes["front"].controller, name) == pytest.approx(value, rel=1e-5)


def test_a_tune_trains_on_every_library_it_is_given_once():
    from gateway.tuning.tune import training_cases

    one, two = cases(PLAY, seed=0), cases(PLAY, seed=2)
    both = training_cases(PLAY, (0, 2, 0))
    assert [c.name for c in both] == [c.name for c in one + two]
    assert len({c.name for c in both}) == len(both)


@pytest.mark.parametrize("args, words", [
    (["--controller", "nosuch"], "no [controllers.nosuch]"),
    (["--controller", "pid"], "knows no parameters"),
    (["--axis", "nose"], "no axis 'nose'"),
    (["--seed", "2", "--train-seed", "0", "--train-seed", "3"], "library of seed 3, which --train-seed also names"),
])
def test_tune_refuses_what_it_cannot_tune_with_exit_2(args, words):
    r = CliRunner().invoke(main, ["tune", *args])
    assert r.exit_code == 2 and words in r.output and "Traceback" not in r.output, r.output


def test_the_noise_yardstick_is_pid_with_every_gain_a_trifle_higher_and_nothing_else():
    from gateway.bench.library import noise_yardstick

    pid = CFG.controllers["pid"]
    y = noise_yardstick(pid)
    assert (y.kp, y.ki, y.kd) == pytest.approx((1.001 * pid.kp, 1.001 * pid.ki, 1.001 * pid.kd), rel=1e-12)
    assert (y.velocity_ff, y.acceleration_ff, y.integral_limit) == (pid.velocity_ff, pid.acceleration_ff,
                                                                   pid.integral_limit)


def test_a_case_where_pid_never_ran_is_refused_with_the_reason_not_divided_by_zero():
    from gateway.bench.library import versus_pid
    from gateway.bench.scenario import ScenarioRefused

    ran = {"rms_error": 1e-3, "seat_shock_peak": 0.05, "torque_rms": 50.0}
    assert versus_pid(ran, ran) == {"rms_over_pid": 1.0, "shock_over_pid": 1.0, "torque_over_pid": 1.0}
    dead = {"rms_error": 0.07, "seat_shock_peak": 0.0, "torque_rms": 0.0}  # an axis faulted at the start
    with pytest.raises(ScenarioRefused, match="did not run"):
        versus_pid(ran, dead)
