"""The torque inverse's fade on fast reversals: the predicted torque's characteristic frequency,
and the plain loop it returns to where the torque reverses faster than its limit (broadband
turbulence, under a limit below it), while a slow cue keeps its compensation."""

from __future__ import annotations

import dataclasses
import math

import pytest

from gateway.bench.motions import library, turbulence
from gateway.config import load_preset
from gateway.control import AxisFeedback
from gateway.control.pid import PidPosition
from gateway.mechanics.gravity import GravityTorque
from gateway.control.torque_inverse import TorqueInverse
from gateway.control.torque_reversals import TorqueFrequency

CFG = load_preset("motion-base-3dof")
# These tests step the controller open loop (the axis held on its reference), where nothing closes
# the static torque's outer integral on the loop's output: it is off here (it is tested closed loop,
# tests/test_compensators.py).
TI = dataclasses.replace(CFG.controllers["torque_inverse"], static_torque_time=0.0)
DT = 1.0 / CFG.cycle_hz
# A limit below every turbulence the library draws and above its slow tilts and its cue, and the
# frequency fade alone (no strong-reversal rule): the preset's limit (15.9 rad/s, tuned) and rule
# let turbulence keep part of its compensation part of the time.
BELOW_TURBULENCE = 12.5
FADING = dataclasses.replace(TI, max_torque_frequency=BELOW_TURBULENCE, strong_reversal=0.0)


@pytest.mark.parametrize("w", [5.0, 8.0, 25.0])
def test_the_characteristic_frequency_of_a_sine_is_its_own(w):
    """(ω well above 1/time, below the cutoff: the running mean follows slower sines, which read high.)"""
    f = TorqueFrequency(1.0, 60.0)
    est = 0.0
    for i in range(int(10.0 / DT)):
        est = f.step(5.0 + 30.0 * math.sin(w * i * DT), DT)
    assert est == pytest.approx(w, rel=0.05)


def test_cycle_to_cycle_jitter_does_not_count_as_fast_reversals():
    """A slow sine with a reference's jitter on it (±2 N·m switching every cycle, as a ramp
    following a stream of steps makes): still the sine's own frequency, within 10 %."""
    f = TorqueFrequency(1.0, 32.5)
    est = 0.0
    for i in range(int(10.0 / DT)):
        est = f.step(30.0 * math.sin(8.0 * i * DT) + (2.0 if i % 2 else -2.0), DT)
    assert est == pytest.approx(8.0, rel=0.1)


def _follow(controller, motion, seconds):
    """Step the controller on a motion with the axis exactly on its reference (motor and load), so
    its torque is its feed-forward and its loop's answer to its own offset (open loop: what the
    integral took in stays)."""
    out = []
    for i in range(int(seconds / DT)):
        r = motion(i * DT)
        fb = AxisFeedback(motor_position=r.position, motor_velocity=r.velocity, load_position=r.position,
                          last_torque=out[-1] if out else 0.0)
        out.append(controller.step(r, fb, DT))
    return out


class _PlainLoop(PidPosition):
    """The PID the faded inverse is: its loop with the model's inertia and viscous feed-forward,
    and the model's weight (a steady torque, not the play's business)."""

    def __init__(self):
        m = TI.model
        super().__init__(dataclasses.replace(TI.loop, velocity_ff=m.motor_viscous + m.load_viscous,
                                             acceleration_ff=m.motor_inertia + m.load_inertia))
        self.gravity = GravityTorque(TI.gravity)

    def step(self, reference, feedback, dt):
        return super().step(reference, feedback, dt) + self.gravity(reference.position)


def test_on_broadband_turbulence_the_inverse_fades_to_the_plain_loop():
    motion = turbulence(3, 1.3)  # the library's strong turbulence
    ti = TorqueInverse(FADING, DT, has_load_encoder=True)
    torque = _follow(ti, motion, 10.0)
    plain = _follow(_PlainLoop(), motion, 10.0)
    assert ti.reach < 0.02
    late = slice(int(8.0 / DT), None)
    extra = [a - b for a, b in zip(torque[late], plain[late])]
    assert max(extra) - min(extra) < 1.0, (min(extra), max(extra))  # N·m, of a torque of tens: all that
    # is left is the constant the integral took in while the compensation was fading out


def test_a_slow_cue_keeps_its_compensation_and_a_reset_starts_from_the_plain_loop():
    cue = library()[0]  # the default machine's cue: reversals at 1.3 Hz
    ti = TorqueInverse(TI, DT, has_load_encoder=True)
    _follow(ti, cue, 10.0)
    assert ti.reach > 0.95
    ti.reset(0.0)
    assert ti.reach == 0.0


def test_without_a_limit_the_compensation_never_fades_on_frequency():
    motion = turbulence(3, 1.3)
    ti = TorqueInverse(dataclasses.replace(TI, max_torque_frequency=0.0), DT, has_load_encoder=True)
    torque = _follow(ti, motion, 10.0)
    plain = _follow(_PlainLoop(), motion, 10.0)
    assert ti.reach == 1.0
    late = slice(int(8.0 / DT), None)
    extra = [a - b for a, b in zip(torque[late], plain[late])]
    assert max(extra) - min(extra) > 5.0  # N·m: the play's crossings and the Coulomb terms are there


def test_the_library_reports_turbulence_above_a_limit_and_its_slow_tilts_and_cue_below():
    from gateway.bench.library import torque_frequency

    limit = BELOW_TURBULENCE
    for seed in (0, 1):
        motions = library(seed=seed)
        for m in motions:
            w = torque_frequency(m, TI, DT)
            if m.family == "turbulence":
                assert w > limit, (m.name, w)
            elif m.family == "slow":
                assert w < limit, (m.name, w)
    assert torque_frequency(library()[0], TI, DT) < limit  # the bench cue
    assert torque_frequency(motions[0], CFG.controllers["pid"], DT) is None


def test_fast_tones_whose_every_reversal_is_strong_keep_their_compensation():
    """The fast tones (1 + 3.6 Hz, every reversal at least 45 N·m) read faster than any turbulence;
    the preset's strong_reversal keeps their compensation, as it keeps it on the fast tiny motion;
    without it they are the plain loop's."""
    motions = {m.name: m for m in library()}
    for name in ("tones-fast", "tiny-6.5mrad-3.6Hz"):
        assert TI.strong_reversal > 0.0
        ti = TorqueInverse(TI, DT, has_load_encoder=True)
        _follow(ti, motions[name], 10.0)
        assert ti.reach > 0.9, (name, ti.reach)
        ti = TorqueInverse(dataclasses.replace(TI, strong_reversal=0.0), DT, has_load_encoder=True)
        _follow(ti, motions[name], 10.0)
        assert ti.reach < 0.05, (name, ti.reach)
