"""The flank the load encoder sees: an offset of half the play toward it where the compensation has
faded and the gear dwells there, moving only after a landing, slowly, and only where the
prediction agrees."""

from __future__ import annotations

import dataclasses

import pytest

from gateway.bench.library import MISMATCHES, Case, run_one
from gateway.bench.motions import library
from gateway.bench.scenarios.ensica import AXIS, balanced_axis
from gateway.control.measured_flank import CONTACT_HOLD, MeasuredFlank

CFG = balanced_axis()
TI = CFG.controllers["torque_inverse"]
PLAY = CFG.axes[AXIS].plant.shaft.backlash
HALF = PLAY / 2
DT = 1.0 / CFG.cycle_hz
MOTIONS = {m.name: m for m in library(PLAY)}
GRID = {p.name: p for p in MISMATCHES}


def run(flank: MeasuredFlank, twist: float, predicted: int, seconds: float) -> list[tuple[float, float]]:
    """(offset, its speed) each cycle while the twist reads `twist` and the prediction says `predicted`."""
    out = []
    for _ in range(round(seconds / DT)):
        flank.observe(twist, HALF, DT)
        before = flank.position
        out.append((flank.step(predicted, HALF, DT), (flank.position - before) / DT))
    return out


def test_a_gear_that_dwells_on_a_flank_gets_half_the_play_toward_it_within_the_offset_s_limits():
    f = MeasuredFlank(dwell=1.0, acceleration=0.05, speed=0.02)
    trace = run(f, 1.02 * HALF, +1, 1.0)  # on the + flank: nothing until the contact has lasted `dwell`
    assert f.flank == 1 and all(p == 0.0 for p, _ in trace)
    trace += run(f, 1.02 * HALF, +1, 3.0)
    assert trace[-1][0] == pytest.approx(HALF, rel=1e-3)
    speeds = [v for _, v in trace]
    assert max(abs(v) for v in speeds) <= 0.02 * 1.001
    assert max(abs(b - a) / DT for a, b in zip(speeds, speeds[1:])) <= 0.05 * 1.05
    # the other flank: taken after CONTACT_HOLD only, and the offset turns toward it at the same limits
    run(f, -1.02 * HALF, -1, 0.5 * CONTACT_HOLD)
    assert f.flank == 1
    trace = run(f, -1.02 * HALF, -1, 4.0)
    assert f.flank == -1 and trace[-1][0] == pytest.approx(-HALF, rel=1e-3)
    assert max(abs(v) for _, v in trace) <= 0.02 * 1.001


def test_a_prediction_of_the_other_flank_stops_the_offset_and_it_never_backs_the_motor_off_its_flank():
    f = MeasuredFlank(dwell=1.0, acceleration=0.05, speed=0.02)
    assert all(p == 0.0 for p, _ in run(f, 1.02 * HALF, -1, 4.0))  # the model says the other flank: none
    f.reset()
    run(f, 1.02 * HALF, +1, 1.5)  # the gate half open: the offset on its way
    grown = f.position
    assert 0.0 < grown < HALF
    # the model now sees the other flank: the offset stops, and holds while the gear is on this one
    held = run(f, 1.02 * HALF, -1, 2.0)
    assert all(p >= grown - 1e-12 for p, _ in held) and held[-1][0] == pytest.approx(held[-2][0], abs=1e-12)
    # the gear lands on the other flank: from there the offset turns toward it (no farther than none,
    # while the contacts there are short)
    back = run(f, -1.02 * HALF, -1, 0.6)
    assert f.flank == -1 and back[-1][0] < 0.5 * held[-1][0]
    assert all(v <= 1e-12 for _, v in back)  # every move toward the − flank


def test_a_floating_gear_with_short_contacts_gets_no_offset():
    """Light turbulence: the load floats between contacts of a tenth of a second."""
    f = MeasuredFlank(dwell=1.0, acceleration=0.05, speed=0.02)
    for _ in range(40):
        run(f, 1.02 * HALF, +1, 0.1)
        run(f, 0.3 * HALF, +1, 0.1)  # in the gap
    assert f.average_contact < 0.2 and f.position == 0.0


def test_off_or_without_a_load_encoder_nothing_moves():
    f = MeasuredFlank(dwell=0.0, acceleration=0.1, speed=0.02)
    assert all(p == 0.0 for p, _ in run(f, 1.02 * HALF, +1, 5.0))
    with pytest.raises(ValueError):
        MeasuredFlank(dwell=1.0, acceleration=0.0, speed=0.02)
    no_load_encoder = dataclasses.replace(CFG, axes={a: dataclasses.replace(
        ax, encoder=dataclasses.replace(ax.encoder, load_counts_per_rev=0)) for a, ax in CFG.axes.items()})
    case = Case(MOTIONS["slow-0.05Hz"])
    on, off = (run_one(no_load_encoder, AXIS, case, dataclasses.replace(TI, flank_dwell=d)) for d in (1.0, 0.0))
    assert on == off


@pytest.mark.parametrize("case", [Case(MOTIONS["slow-0.05Hz"]), Case(MOTIONS["washout-slow"]),
                                  Case(MOTIONS["turbulence-s1-0.5"], GRID["cabin +10 kg"])],
                         ids=lambda c: c.name)
def test_where_the_gear_dwells_the_load_tracks_closer_for_no_more_shock_or_torque(case):
    """A slow tilt, a washout's hold and a pilot heavier than the springs were set for under light
    turbulence: the measured flank takes a twentieth or more off the load's tracking error, for no more
    seat shock than without it (or under the perception threshold) and the same torque."""
    on = run_one(CFG, AXIS, case, TI)
    off = run_one(CFG, AXIS, case, dataclasses.replace(TI, flank_dwell=0.0))
    assert on["rms_error"] < 0.95 * off["rms_error"], (on["rms_error"], off["rms_error"])
    assert on["seat_shock_peak"] <= max(1.05 * off["seat_shock_peak"], 0.035), (on["seat_shock_peak"],
                                                                               off["seat_shock_peak"])
    assert on["torque_rms"] <= 1.02 * off["torque_rms"]
