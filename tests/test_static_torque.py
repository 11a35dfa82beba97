"""The static torque the model's weight misses: learnt from what the loop holds, bounded, and what
it saves a torque inverse on a cabin heavier or lighter than its springs were set for."""

from __future__ import annotations

import dataclasses
import math

import pytest

from gateway.bench.library import MISMATCHES, Case, run_one
from gateway.bench.metrics import PERCEPTION
from gateway.bench.motions import library
from gateway.bench.scenarios.ensica import AXIS, balanced_axis
from gateway.bench.simulate import simulate
from gateway.bench.variants import with_controller
from gateway.control.static_torque import FASTEST, StaticTorque
from gateway.mechanics.gravity import crank_torque

CFG = balanced_axis()
TI = CFG.controllers["torque_inverse"]
PLAY = CFG.axes[AXIS].plant.shaft.backlash
TINY = next(m for m in library(PLAY) if m.name.startswith("tiny-8.7mrad"))  # a tiny motion at 1 Hz
CABIN = {p.name: p for p in MISMATCHES if p.name.startswith("cabin")}


def test_it_integrates_the_loops_output_within_its_bound_and_ignores_what_is_not_a_number():
    s = StaticTorque(2.0, 100.0)
    assert s.step(None, 0.002) == 0.0  # no loop output yet
    assert s.step(50.0, 0.002) == pytest.approx(50.0 * 0.002 / FASTEST)  # right after a reset: the fastest
    assert s.step(math.nan, 0.002) == pytest.approx(0.4)
    assert s.step(math.inf, 0.002) == pytest.approx(0.4)
    for _ in range(100_000):
        s.step(-600.0, 0.002)
    assert s.value == -100.0
    s.reset()
    assert s.value == 0.0
    off = StaticTorque(0.0, 100.0)
    assert off.step(600.0, 0.002) == 0.0
    with pytest.raises(ValueError):
        StaticTorque(-1.0, 100.0)


def test_its_memory_grows_from_the_fastest_after_a_reset_to_its_time_constant():
    """A constant loop output c for t seconds: c·t/FASTEST while t ≤ FASTEST, then c·(1 + ln(t/FASTEST))
    (the gain dt/t) until t reaches the time constant, and c/time per second from there."""
    s, dt, c = StaticTorque(2.0, 1e9), 0.001, 1.0
    for _ in range(round(FASTEST / dt)):
        s.step(c, dt)
    assert s.value == pytest.approx(c, rel=0.01)
    for _ in range(round((2.0 - FASTEST) / dt)):
        s.step(c, dt)
    assert s.value == pytest.approx(c * (1.0 + math.log(2.0 / FASTEST)), rel=0.01)
    before = s.value
    for _ in range(round(1.0 / dt)):
        s.step(c, dt)
    assert s.value - before == pytest.approx(c * 1.0 / 2.0, rel=0.01)


@pytest.mark.parametrize("cabin", sorted(CABIN))
def test_a_cabin_off_its_springs_weight_is_learnt_and_the_inverse_crosses_no_play_the_weight_forbids(cabin):
    """A pilot 10 kg per crank heavier or lighter than the springs were set for leaves ±29 N·m on
    the shaft, which keeps the gear on one flank through a tiny motion's reversals (PID feels no
    shock at all). The inverse learns that torque within 15 % and stays below the seat's perception
    threshold; without it (static_torque_time 0) it planned crossings on the model's torque and
    its play estimate sorted one flank's samples onto two: ten times the threshold."""
    case = Case(TINY, CABIN[cabin])
    machine = case.machine(CFG)
    g = machine.axes[AXIS].load.gravity
    missed = crank_torque(g.weight_torque, g.crank_offset, g.balance, g.spring_rate, 0.0)  # the model's is 0 there
    assert abs(missed) > 25.0
    held = {}
    simulate(with_controller(machine, TI), TINY.duration,
             prepare=lambda gw: held.setdefault("controller", gw.axes[AXIS].controller))
    assert held["controller"].static.value == pytest.approx(missed, rel=0.15)
    assert run_one(CFG, AXIS, case, TI)["seat_shock_peak"] < PERCEPTION
    without = run_one(CFG, AXIS, case, dataclasses.replace(TI, static_torque_time=0.0))
    assert without["seat_shock_peak"] > 3 * PERCEPTION


def test_the_static_torque_is_no_swing_the_weak_torque_fade_keeps_to_the_swings_about_it():
    """A tiny motion's predicted torque swings by under 10 N·m, far under weak_torque: the play's
    compensation fades out, with or without 40 N·m of static torque on it (read as a swing, the
    static torque put the envelope at 49 N·m and gave the compensation back about 0.7 of its
    authority)."""
    from gateway.control import AxisFeedback
    from gateway.control.torque_inverse import TorqueInverse

    dt = 1.0 / CFG.cycle_hz
    held = dataclasses.replace(TI, static_torque_time=0.0)  # the static torque as set, not learnt
    for static in (0.0, 40.0, -40.0):
        ti = TorqueInverse(held, dt, has_load_encoder=True)
        ti.static.value = static
        for i in range(int(6.0 / dt)):
            r = TINY(i * dt)
            ti.step(r, AxisFeedback(motor_position=r.position, motor_velocity=r.velocity,
                                    load_position=r.position, last_torque=0.0), dt)
        assert ti.authority < 0.05, (static, ti.authority)
