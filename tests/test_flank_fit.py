"""The play from the load encoder by a fit of the twist on both flanks: it recovers the play when
the model's stiffness and inertias are wrong, leaves the gap's samples out, and says when it
cannot tell (too few samples on a flank)."""

from __future__ import annotations

import numpy as np
import pytest

from gateway.bench.scenarios.identify import plant_off
from gateway.bench.scenarios.ensica import balanced_axis, with_sensor
from gateway.bench.simulate import simulate
from gateway.bench.variants import with_controller, with_shaft
from gateway.config.schema import DriveModelConfig, PlayAdaptationConfig
from gateway.control.base import AxisFeedback
from gateway.control.flank_fit import FlankFit
from gateway.control.play_estimate import PlayEstimate
from gateway.control.torque_observer import LoadTorqueObserver


def _samples(rng, play=2.2e-3, compliance=1 / 48000.0, n=400, gap=0):
    """(torque, twist) on both flanks, then `gap` samples from the ends of crossings: torque
    beyond the threshold, the twist still inside the gap."""
    out = []
    for i in range(n):
        side = 1 if i % 2 else -1
        torque = side * rng.uniform(10.0, 60.0)
        out.append((torque, side * play / 2 + compliance * torque + rng.normal(0.0, 1e-5)))
    for i in range(gap):
        side = 1 if i % 2 else -1
        out.append((side * rng.uniform(10.0, 20.0), side * rng.uniform(-1.0, 0.9) * play / 2))
    return out


def _fitted(samples, **kw):
    fit = FlankFit(len(samples) + 10, min_samples=20, **kw)
    for s in samples:
        fit.add(*s)
    return fit, fit.fit_now()


def test_the_flank_fit_recovers_play_and_compliance():
    fit, (plus, minus) = _fitted(_samples(np.random.default_rng(1)))
    assert plus - minus == pytest.approx(2.2e-3, rel=0.01)
    assert fit.compliance == pytest.approx(1 / 48000.0, rel=0.03)


def test_the_flank_fit_trims_samples_from_the_gap():
    samples = _samples(np.random.default_rng(2), gap=60)
    _, (plus, minus) = _fitted(samples)
    assert plus - minus == pytest.approx(2.2e-3, rel=0.03)
    _, (p0, m0) = _fitted(samples, iterations=0)
    assert abs(p0 - m0 - 2.2e-3) > 2 * abs(plus - minus - 2.2e-3)  # the trim is what helps


def test_a_fit_spread_over_steps_is_the_fit_made_at_once():
    samples = _samples(np.random.default_rng(3), n=5000, gap=300)
    _, whole = _fitted(samples)
    fit = FlankFit(len(samples) + 10, min_samples=20, chunk=300)
    for s in samples:
        fit.add(*s)
    fit.start()
    steps = 0
    while not fit.step():
        steps += 1
        fit.add(30.0, 0.0)  # samples keep coming while the fit goes over the window as it stood
    assert steps > 10
    assert fit.result == pytest.approx(whole, rel=1e-9)


def test_the_flank_fit_says_nothing_until_both_flanks_have_samples():
    fit = FlankFit(100, min_samples=20)
    for _ in range(40):
        fit.add(30.0, 1e-3 + 30.0 / 40000)
    assert fit.fit_now() is None
    with pytest.raises(ValueError):
        FlankFit(10, min_samples=20)


def test_the_load_side_torque_is_the_load_inertia_times_its_acceleration():
    model = DriveModelConfig(motor_inertia=41.6, load_inertia=15.0, stiffness=40000.0)
    obs = LoadTorqueObserver(model, 0.01, 0.002)
    a = 2.0
    for i in range(400):
        t = 0.002 * i
        torque, _ = obs.step(0.5 * a * t * t, 0.0)
    assert torque == pytest.approx(15.0 * a, rel=1e-3)


def test_a_static_torque_that_wanders_while_it_is_learnt_sorts_the_samples_but_does_not_move_the_play():
    """The weight the model misses (6 N·m here) sorts the samples onto their flanks; its estimate
    wanders with the motion while it is learnt (±4 N·m, lagging). Regressed on, that wander leaked
    into the offsets through the compliance, and not alike on both flanks: the play came out 1.9 %
    long. Fitted on the load-side torque alone it is 0.6 % short (0.2 % without the wander, which
    still moves the samples near the gate in and out)."""
    dt, play, k, jl, missing = 0.002, 4.4e-3, 40000.0, 15.0, 6.0
    model = DriveModelConfig(motor_inertia=41.6, load_inertia=jl, stiffness=k)
    est = PlayEstimate(0.8 * play, PlayAdaptationConfig(sensor="load", error="fit"), model, True, dt)
    w, amplitude = 2.0 * np.pi * 1.5, 0.03
    for i in range(int(12.0 / dt)):
        t = i * dt
        load = amplitude * np.sin(w * t)
        shaft = -jl * amplitude * w * w * np.sin(w * t) + missing  # the load's inertia and the weight missed
        twist = np.copysign(play / 2.0, shaft) + shaft / k
        learnt = missing + 4.0 * np.sin(w * t - 1.5)
        est.update(1 if shaft > 0 else -1, AxisFeedback(load + twist, 0.0, load, 0.0), 0.0, 0.0, dt, learnt)
    assert est.flank_fit.result is not None  # it learnt, not kept the configured play
    assert est.play == pytest.approx(play, rel=0.01)


@pytest.mark.parametrize("inverse", ["torque_inverse", "fuzzy_inverse"])
def test_the_load_encoder_estimate_holds_with_the_model_stiffness_and_inertia_off(inverse):
    """Half the nominal play, the plant 20 % stiffer and 20 % lighter than the model: the default
    estimate ends within 5 % (the model's own twist T̂/k̂s put it 27 % off): the fuzzy inverse at
    3.6 %, the torque inverse at 2.5 % (5.1 % while its fit regressed on the static torque it was
    still learning)."""
    base = balanced_axis()
    true = 0.5 * base.axes["front"].plant.shaft.backlash
    cfg = plant_off(with_shaft(base, backlash=true), 1.2, 0.8)
    c = with_sensor(cfg.controllers[inverse], "load")
    assert c.adaptation.error == "fit"  # the default
    tr = simulate(with_controller(cfg, c), 10.0)["front"]
    est = tr["play_plus"] - tr["play_minus"]
    assert est[0] == pytest.approx(2 * true, rel=1e-6)  # starts at the configured play
    assert est[-1] == pytest.approx(true, rel=0.05)
