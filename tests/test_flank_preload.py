"""The torque inverse's preload: where its compensation has faded out on weak swings, the shaft
keeps the torque it carried on its flank (up to `preload`) while the predicted torque dwells near
zero without reversing, so the gear does not float off its flank and land."""

from __future__ import annotations

import dataclasses
import math

from gateway.bench.library import Case, cases, run_one
from gateway.bench.metrics import PERCEPTION
from gateway.bench.scenarios.ensica import AXIS, balanced_axis
from gateway.control import AxisFeedback, Reference
from gateway.control.torque_inverse import TorqueInverse

CFG = balanced_axis()
TI = CFG.controllers["torque_inverse"]
DT = 1.0 / CFG.cycle_hz


def test_the_default_inverse_has_a_preload():
    assert TI.preload > 0.0


def test_a_shaft_torque_that_dwells_near_zero_keeps_its_flank_and_the_seat_feels_no_landing():
    """Tones on a cabin 10 kg heavier than its springs were set for (a library drawn with a seed no
    tuning saw): at a reversal of the velocity the load's friction flips and the shaft torque the
    inverse predicts drops from 7.8 to 1.8 N·m for some 70 ms, without reversing. Fed forward as
    predicted, the gear lifted off its flank, floated 48 ms and landed at 2.4 times the seat's
    perception threshold (PID: 0.003 m/s²). Held on its flank, it does not float."""
    case: Case = next(c for c in cases(CFG.axes[AXIS].plant.shaft.backlash, seed=9)
                      if c.name == "tones-s9 / cabin +10 kg")
    held = run_one(CFG, AXIS, case, TI)
    free = run_one(CFG, AXIS, case, dataclasses.replace(TI, preload=0.0))
    assert free["seat_shock_peak"] > 2.0 * PERCEPTION
    assert held["seat_shock_peak"] < PERCEPTION
    assert held["rms_error"] < 1.02 * free["rms_error"]
    assert held["torque_rms"] < 1.02 * free["torque_rms"]


def _sine(controller, amplitude: float, hz: float, seconds: float = 8.0):
    """(predicted torque, preload torque) per cycle of a sine followed exactly."""
    ti = TorqueInverse(controller, DT, has_load_encoder=True)
    w = 2.0 * math.pi * hz
    out = []
    for i in range(int(seconds / DT)):
        t = i * DT
        r = Reference(amplitude * math.sin(w * t), amplitude * w * math.cos(w * t),
                      -amplitude * w * w * math.sin(w * t))
        ts = ti.predicted_shaft_torque(r)
        ti.step(r, AxisFeedback(motor_position=r.position, motor_velocity=r.velocity, load_position=r.position,
                                last_torque=0.0), DT)
        out.append((ts, ti.preload_torque))
    return out[int(3.0 / DT):], ti


def _sign_changes(values) -> int:
    signs = [v > 0.0 for v in values if v != 0.0]
    return sum(1 for a, b in zip(signs, signs[1:]) if a != b)


def test_the_preload_lets_a_reversal_through_and_is_continuous_where_it_lets_go():
    """A 0.5 Hz sine whose predicted torque swings by ±13 to 17 N·m, under weak_torque (the
    compensation fades out): the torque fed forward (predicted plus preload) still reverses at every
    reversal of the predicted torque, and the preload never steps (it would, by up to 2·preload,
    where the flank it holds changes, if it were not let go first)."""
    controller = dataclasses.replace(TI, static_torque_time=0.0)
    run, ti = _sine(controller, 0.1, 0.5)
    assert ti.authority < 0.1  # faded: the preload applies
    ts = [a for a, _ in run]
    fed = [a + b for a, b in run]
    preload = [b for _, b in run]
    assert max(map(abs, ts)) > 1.5 * TI.preload  # the torque does reverse, well past the preload
    assert min(preload) < -0.5 * TI.preload and max(preload) > 0.5 * TI.preload  # held on both flanks in turn
    assert _sign_changes(fed) == _sign_changes(ts) >= 4
    steps = [abs(b - a) for a, b in zip(preload, preload[1:])]
    assert max(steps) < 0.25 * TI.preload, max(steps)  # the predicted torque moves by up to 0.3 N·m a cycle


def test_a_torque_that_reverses_faster_than_half_the_fade_time_is_never_held():
    """A tiny 1.5 Hz motion's predicted torque reverses every 0.33 s: each flank is let go before
    the preload takes hold (half of fade_time on it), so the feed-forward is the model's alone (held
    there, its swings cost up to 1.032 of PID's torque on the library's tiny motions)."""
    run, _ = _sine(dataclasses.replace(TI, static_torque_time=0.0), 0.01, 1.5)
    assert max(abs(a) for a, _ in run) > 0.5 * TI.preload
    assert all(b == 0.0 for _, b in run)


def test_where_the_compensation_is_in_force_the_preload_adds_nothing():
    """Without the weak-torque fade (weak_torque 0: the inverse crosses the play itself, on every
    reversal it predicts) and without a preload, nothing is added to the feed-forward."""
    for controller in (dataclasses.replace(TI, static_torque_time=0.0, weak_torque=0.0),
                       dataclasses.replace(TI, static_torque_time=0.0, preload=0.0)):
        run, _ = _sine(controller, 0.1, 0.5)
        assert all(b == 0.0 for _, b in run)
