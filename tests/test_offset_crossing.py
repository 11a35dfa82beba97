"""The torque inverse's offset crosses its whole swing between two reversals of a fast motion: the
play and the shaft's twist, which on a small fast motion near a reversal of a slow tilt is
about twice the play. An offset whose acceleration limit cannot cross that swing in time lags the
motion, and a lagging offset adds error instead of taking it away."""

from __future__ import annotations

import dataclasses

import pytest

from gateway.bench.library import Case, cases, run_one
from gateway.bench.motions import tiny
from gateway.bench.scenarios.ensica import AXIS, balanced_axis

CFG = balanced_axis()
PLAY = CFG.axes[AXIS].plant.shaft.backlash
TI = CFG.controllers["torque_inverse"]
PID = CFG.controllers["pid"]


def _against_pid(case: Case, *controllers) -> list[dict[str, float]]:
    """Each controller's tracking error, seat shock and torque over PID's on the case."""
    p = run_one(CFG, AXIS, case, PID)
    return [{k: m[k] / p[k] for k in ("rms_error", "seat_shock_peak", "torque_rms")}
            for m in (run_one(CFG, AXIS, case, c) for c in controllers)]


@pytest.mark.parametrize("amplitude, hz", [(2.0, 4.0), (3.0, 3.83)])
def test_a_small_fast_motion_near_a_reversal_is_tracked_better_than_pid(amplitude, hz):
    """Tiny motions of the library's draw (2 and 3 plays at up to 4 Hz, reversals 125 ms apart),
    past what the canonical library held when the limit was set: the inverse tracks with at most
    0.7 of PID's error and takes less torque and no more shock. With the offset's acceleration at
    2 rad/s² (the offset needs 137 ms to cross 9.4 mrad) it had 1.4 to 1.6 times PID's error,
    shock and 1.2 times its torque."""
    [ratios] = _against_pid(Case(tiny(amplitude * PLAY, hz)), TI)
    assert ratios["rms_error"] < 0.7, ratios
    assert ratios["seat_shock_peak"] < 1.0, ratios
    assert ratios["torque_rms"] < 1.0, ratios


def test_the_held_out_case_that_found_it_is_no_worse_than_pid():
    """The second tiny motion of the library seed 12 draws (12.9 mrad at 3.83 Hz on a 27 mrad
    tilt), the case no tuning saw where the inverse lost to PID; and with the old limit it still
    loses (so this test can fail)."""
    case = next(c for c in cases(PLAY, seed=12) if c.name.startswith("tiny-12.9mrad"))
    now, before = _against_pid(case, TI, dataclasses.replace(TI, max_offset_acceleration=2.0))
    assert max(now.values()) < 1.0
    assert before["rms_error"] > 1.2
