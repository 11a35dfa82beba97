"""The on-line correction of the feed-forward inertia: it finds the inertia the loop is supplying,
stays inside its bounds, is off where the compensation has faded out and when the motion does not
excite it, survives non-finite input, and in closed loop removes the worst held-out case of the
library (a motor lighter than the model) without costing the nominal plant. Its friction scale
finds the plant's Coulomb friction, stays inside its bounds, and in closed loop takes the torque a
plant with a third of the model's friction cost back under PID's."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from gateway.bench.library import cases, run_one, versus_pid
from gateway.bench.variants import only_axis
from gateway.config import load_preset
from gateway.config.schema import InertiaAdaptationConfig
from gateway.control.base import Reference
from gateway.control.inertia_correction import InertiaCorrection

CFG = load_preset("motion-base-3dof")
TI = CFG.controllers["torque_inverse"]
MODEL = TI.model
J = MODEL.motor_inertia + MODEL.load_inertia
DT = 1.0 / CFG.cycle_hz


def multisine(t: float, scale: float = 1.0) -> Reference:
    """A reference of three tones, rad: position, velocity, acceleration."""
    tones = [(0.02, 1.1), (0.01, 2.3), (0.005, 4.1)]
    w = [2 * math.pi * f for _, f in tones]
    p = sum(a * math.sin(wi * t) for (a, _), wi in zip(tones, w))
    v = sum(a * wi * math.cos(wi * t) for (a, _), wi in zip(tones, w))
    acc = sum(-a * wi * wi * math.sin(wi * t) for (a, _), wi in zip(tones, w))
    return Reference(scale * p, scale * v, scale * acc)


def drive(corr: InertiaCorrection, missing: float, seconds: float, share: float = 1.0,
          scale: float = 1.0, noise: float = 0.0) -> list[float]:
    """A loop that supplies `missing`·ÿd (kg·m²) plus a velocity and a constant term, less what the
    correction already feeds forward; returns the applied correction each cycle."""
    rng = np.random.default_rng(1)
    out, applied, u = [], 0.0, None
    for k in range(int(seconds / DT)):
        ref = multisine(k * DT, scale)
        applied = corr.step(ref, u, share, DT)
        out.append(applied)
        u = (missing - applied) * ref.acceleration + 3.0 * ref.velocity + 7.0 + noise * rng.standard_normal()
    return out


def drive_friction(corr: InertiaCorrection, friction: float, seconds: float) -> list[float]:
    """A loop that supplies the Coulomb friction `friction` (N·m) less what the feed-forward holds,
    the model's F̂m + F̂l times the correction's scale, plus a velocity and a constant term; returns
    the scale each cycle."""
    out, u = [], None
    for k in range(int(seconds / DT)):
        ref = multisine(k * DT)
        sign = math.tanh(ref.velocity / MODEL.coulomb_speed)
        fed = corr.friction_scale * corr.friction * sign
        corr.step(ref, u, 1.0, DT, friction_fed=fed)
        out.append(corr.friction_scale)
        u = friction * sign - fed + 3.0 * ref.velocity + 7.0
    return out


F = MODEL.motor_coulomb + MODEL.load_coulomb


def test_its_fit_is_the_fading_memory_least_squares_of_the_filtered_regressors():
    """The per-cycle update (written out for speed) against its definition: each regressor and the
    target through two first-order lags, then Gram = Σ λ^(n−i)·p·pᵀ and moment = Σ λ^(n−i)·p·y,
    over steps of changing length."""
    corr = InertiaCorrection(InertiaAdaptationConfig(enabled=True), MODEL)
    rng = np.random.default_rng(7)
    c = corr.cfg
    s1 = np.zeros(6)
    s2 = np.zeros(6)
    gram, moment = np.zeros((5, 5)), np.zeros(5)
    for n in range(400):
        dt = DT * (1.0 if n % 7 else 2.0)
        x = np.append(rng.standard_normal(4), 1.0)
        y = float(rng.standard_normal())
        corr._learn(tuple(x), y, dt)
        k, forget = min(1.0, dt * c.bandwidth), math.exp(-dt / c.memory)
        s1 += k * (np.append(x, y) - s1)
        s2 += k * (s1 - s2)
        p = s2[:5]
        gram = forget * gram + np.outer(p, p)
        moment = forget * moment + p * s2[5]
    upper = [gram[i, j] for i in range(5) for j in range(i, 5)]
    np.testing.assert_allclose(corr._gram, upper, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(corr._moment, moment, rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("friction, cfg, expected", [
    (0.3 * F, InertiaAdaptationConfig(enabled=True), 0.3),  # a third of the model's: found
    (1.0 * F, InertiaAdaptationConfig(enabled=True), 1.0),  # the model's: left as it is
    (0.0, InertiaAdaptationConfig(enabled=True), 0.1),  # none: at most 90 % off
    (3.0 * F, InertiaAdaptationConfig(enabled=True), 1.0),  # more: never added by default
    (3.0 * F, InertiaAdaptationConfig(enabled=True, max_friction_increase=1.0), 2.0),
    (0.3 * F, InertiaAdaptationConfig(enabled=True, max_friction_reduction=0.0), 1.0),  # off
])
def test_its_friction_scale_finds_the_plant_s_friction_inside_its_bounds(friction, cfg, expected):
    corr = InertiaCorrection(cfg, MODEL)
    out = drive_friction(corr, friction, seconds=12.0)
    assert corr.friction_scale == pytest.approx(expected, abs=0.03)
    assert all(1.0 - cfg.max_friction_reduction - 1e-9 <= x <= 1.0 + cfg.max_friction_increase + 1e-9 for x in out)


def test_it_finds_the_inertia_the_loop_supplies():
    corr = InertiaCorrection(InertiaAdaptationConfig(enabled=True), MODEL)
    out = drive(corr, missing=-12.0, seconds=12.0, noise=5.0)
    assert corr.fitted == pytest.approx(-12.0, rel=0.05)
    assert out[-1] == pytest.approx(-12.0, rel=0.05)


@pytest.mark.parametrize("missing, cfg, expected", [
    (-100.0, InertiaAdaptationConfig(enabled=True), -0.4 * J),  # at most 40 % off
    (+10.0, InertiaAdaptationConfig(enabled=True), 0.0),  # never on by default
    (+100.0, InertiaAdaptationConfig(enabled=True, max_increase=0.1), 0.1 * J),
    (-100.0, InertiaAdaptationConfig(enabled=True, max_reduction=0.0), 0.0),
])
def test_it_stays_inside_its_bounds(missing, cfg, expected):
    corr = InertiaCorrection(cfg, MODEL)
    out = drive(corr, missing=missing, seconds=8.0)
    assert corr.fitted == pytest.approx(expected, abs=1e-9)
    lo, hi = -cfg.max_reduction * J - 1e-9, cfg.max_increase * J + 1e-9
    assert all(lo <= x <= hi for x in out)


def test_it_is_scaled_by_the_compensation_in_force_and_off_when_that_is_off():
    off = InertiaCorrection(InertiaAdaptationConfig(enabled=True), MODEL)
    assert all(x == 0.0 for x in drive(off, missing=-12.0, seconds=8.0, share=0.0))
    half = InertiaCorrection(InertiaAdaptationConfig(enabled=True), MODEL)
    drive(half, missing=-12.0, seconds=12.0, share=0.5)
    assert half.applied == pytest.approx(0.5 * half.fitted) and half.fitted == pytest.approx(-12.0, rel=0.05)


def test_a_motion_too_slow_to_tell_inertia_from_the_rest_leaves_it_alone():
    corr = InertiaCorrection(InertiaAdaptationConfig(enabled=True, min_excitation=0.5), MODEL)
    rms = np.sqrt(np.mean([multisine(k * DT, 0.05).acceleration ** 2 for k in range(5000)]))
    assert rms < 0.5 / 1.5  # the motion is well under the configured excitation
    assert all(x == 0.0 for x in drive(corr, missing=-12.0, seconds=8.0, scale=0.05))


def test_non_finite_input_neither_crashes_it_nor_comes_out_nor_stops_its_learning():
    corr = InertiaCorrection(InertiaAdaptationConfig(enabled=True), MODEL)
    drive(corr, missing=-12.0, seconds=6.0)
    before = corr.fitted
    for k in range(200):
        ref = Reference(math.nan, math.inf, math.nan) if k % 2 else multisine(k * DT)
        x = corr.step(ref, math.nan if k % 3 else 1e3, 1.0, DT)
        assert math.isfinite(x)
    assert math.isfinite(corr.fitted) and abs(corr.fitted - before) < 0.1 * J
    drive(corr, missing=-6.0, seconds=20.0)  # and it goes on learning afterwards
    assert corr.fitted == pytest.approx(-6.0, rel=0.1)


def _case(seed: int, name: str):
    return next(c for c in cases(TI.play, seed=seed) if c.name == name)


def test_in_closed_loop_it_removes_the_lighter_motor_s_loss_to_pid_and_keeps_the_nominal_plant():
    """A multisine on a motor 30 % lighter than the model: the feed-forward without correction pushes
    the load ahead, tracking at 1.38 of PID's; corrected, at most 0.8. On the nominal plant's multisine
    it changes nothing that matters (within 3 % of PID's figures). The friction scale is held at 1
    here: this is the inertia's promise."""
    base = only_axis(CFG, "front")
    pid = CFG.controllers["pid"]
    on = dataclasses.replace(TI, inertia=InertiaAdaptationConfig(enabled=True, max_friction_reduction=0.0))
    off = dataclasses.replace(TI, inertia=InertiaAdaptationConfig(enabled=False))
    light = _case(5, "tones-s5 / motor inertia -30%")
    p = run_one(base, "front", light, pid)
    before = versus_pid(run_one(base, "front", light, off), p)
    after = versus_pid(run_one(base, "front", light, on), p)
    assert before["rms_over_pid"] > 1.2 and after["rms_over_pid"] < 0.8
    assert after["torque_over_pid"] < 1.0 and after["shock_over_pid"] < 0.6
    nominal = _case(5, "tones-s5")
    p = run_one(base, "front", nominal, pid)
    before = versus_pid(run_one(base, "front", nominal, off), p)
    after = versus_pid(run_one(base, "front", nominal, on), p)
    for k in before:
        assert after[k] == pytest.approx(before[k], abs=0.03), k


def test_in_closed_loop_its_friction_scale_takes_a_low_friction_plant_s_torque_under_pid_s():
    """Light turbulence on a plant with a third of the model's friction: the Coulomb feed-forward,
    its sign flipped by every reversal, cost 1.03 of PID's torque; with the friction scale learnt it
    is no more than PID's, and tracking no worse than PID's + 2 %."""
    base = only_axis(CFG, "front")
    pid = CFG.controllers["pid"]
    on = dataclasses.replace(TI, inertia=InertiaAdaptationConfig(enabled=True))
    off = dataclasses.replace(TI, inertia=InertiaAdaptationConfig(enabled=True, max_friction_reduction=0.0))
    case = next(c for c in cases(TI.play, seed=3) if c.name.endswith("/ friction x0.3") and "turbulence" in c.name)
    p = run_one(base, "front", case, pid)
    before = versus_pid(run_one(base, "front", case, off), p)
    after = versus_pid(run_one(base, "front", case, on), p)
    assert before["torque_over_pid"] > 1.02 and after["torque_over_pid"] <= 1.0
    assert after["rms_over_pid"] <= 1.02
    nominal = _case(5, "tones-s5")  # and on the nominal plant's multisine it costs nothing that matters
    p = run_one(base, "front", nominal, pid)
    before = versus_pid(run_one(base, "front", nominal, off), p)
    after = versus_pid(run_one(base, "front", nominal, on), p)
    for k in before:
        assert after[k] <= before[k] + 0.03, k
