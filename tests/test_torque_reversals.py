"""How strong the predicted torque's recent reversals were: the weakest excursion between two of
them, over a memory, past a hysteresis."""

from __future__ import annotations

import math

import pytest

from gateway.control.torque_reversals import ReversalStrength

DT = 0.002


def _run(strength, signal, seconds):
    out = []
    for i in range(int(seconds / DT)):
        out.append(strength.step(signal(i * DT), DT))
    return out


def test_a_sine_reads_its_amplitude_once_it_has_reversed_twice():
    s = ReversalStrength(hysteresis=5.0, memory=3.0)
    seen = _run(s, lambda t: 40.0 * math.sin(2 * math.pi * 2.0 * t), 2.0)
    first_full = int((0.25 + 0.25 + 0.05) / DT)  # reversals near 0.25 s and 0.5 s (past the hysteresis)
    assert seen[int(0.2 / DT)] == 0.0  # no excursion between two reversals yet: no strength shown
    assert seen[-1] == pytest.approx(40.0, rel=1e-3)
    assert all(v == pytest.approx(40.0, rel=1e-3) for v in seen[first_full:])


def test_one_weak_excursion_among_strong_ones_is_remembered_for_the_memory_then_forgotten():
    """Strong 2 Hz swings of 40 N·m, but one half-wave between 1.0 and 1.25 s reaches only 12."""
    def signal(t):
        a = 12.0 if 1.0 <= t < 1.25 else 40.0
        return a * math.sin(2 * math.pi * 2.0 * t)

    s = ReversalStrength(hysteresis=5.0, memory=2.0)
    seen = _run(s, signal, 5.0)
    assert seen[int(1.5 / DT)] == pytest.approx(12.0, rel=1e-3)  # ended by the reversal near 1.25 s
    assert seen[int(3.2 / DT)] == pytest.approx(12.0, rel=1e-3)  # still within 2 s of it
    assert seen[int(3.4 / DT)] == pytest.approx(40.0, rel=1e-3)  # forgotten


def test_swings_inside_the_hysteresis_are_no_reversals():
    """A signal that never passes ±hysteresis never reverses; one that stops reversing shows no
    strength once its last excursion leaves the memory."""
    s = ReversalStrength(hysteresis=5.0, memory=1.0)
    assert max(_run(s, lambda t: 4.0 * math.sin(20.0 * t), 2.0)) == 0.0
    s = ReversalStrength(hysteresis=5.0, memory=1.0)
    seen = _run(s, lambda t: 30.0 * math.sin(2 * math.pi * t) if t < 2.0 else 30.0, 4.0)
    assert seen[int(1.9 / DT)] == pytest.approx(30.0, rel=1e-3)
    assert seen[-1] == 0.0


def test_a_motion_that_reversed_only_once_or_twice_shows_no_strength_where_a_count_is_asked():
    """A washout's onset and return: two strong reversals in the memory are not a repeated motion
    when three are asked for; the third makes one."""
    def signal(t):
        return 80.0 * math.sin(2 * math.pi * 1.0 * t) if t < 1.6 else 80.0 * math.sin(2 * math.pi * 1.6)

    s = ReversalStrength(hysteresis=5.0, memory=4.0, count=3)
    seen = _run(s, signal, 2.0)  # reversals near 0, 0.5, 1.0 and 1.5 s: excursions end at 1.0 and 1.5
    assert seen[int(1.4 / DT)] == 0.0  # one complete excursion
    assert seen[-1] == 0.0  # two
    s = ReversalStrength(hysteresis=5.0, memory=4.0, count=3)
    seen = _run(s, lambda t: 80.0 * math.sin(2 * math.pi * 1.0 * t), 2.2)
    assert seen[-1] == pytest.approx(80.0, rel=1e-3)  # the third, ended near 2.0 s
