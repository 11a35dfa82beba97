"""A host that holds one process up for a while, in lock-step: the gateway's watchdogs judge the
drives and the encoders, not the host. The default machine follows its cue; from 1.5 s one core
(the gateway, or the emulator standing in for the drives) is held up: it neither ticks nor reads
the bus, and what arrived meanwhile is handed over with its arrival times once it runs again (a
held-up gateway sends no SYNC, so the drives sample nothing; held-up drives answer the SYNCs they
missed in a burst; ODrive's drives send on their own, so a held-up gateway finds their frames
waiting). A hold-up within the feedback timeout is no fault, at any phase of the cycle, whichever
side it hits and on every drive profile; a longer one faults every axis at zero torque, as silent
feedback or as a loop that did not run."""

from __future__ import annotations

import pytest

from gateway.axis import AxisState
from gateway.config import load_preset
from harness import Machine

PRESETS = ("motion-base-3dof", "motion-base-3dof-cia402", "motion-base-3dof-odrive")
CFG = load_preset(PRESETS[0])
PERIOD = 1.0 / CFG.cycle_hz
TIMEOUT = CFG.axes["front"].watchdog.feedback_timeout  # 20 ms, as on the other profiles' presets


def held_up(preset: str, side: str, start: float, length: float, until: float = 3.0) -> Machine:
    cfg = load_preset(preset)
    assert cfg.axes["front"].watchdog.feedback_timeout == TIMEOUT and cfg.cycle_hz == CFG.cycle_hz
    m = Machine(cfg, **{f"{side}_held_up": (start, length)})
    m.gateway.enable(0.0)
    m.run(until)
    return m


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("side", ["gateway", "emulator"])
@pytest.mark.parametrize("phase", [0.01, 0.35, 0.65], ids=lambda p: f"{p:g}-cycle")
def test_a_hold_up_within_the_feedback_timeout_faults_nothing(preset, side, phase):
    """Held up for the timeout less one cycle (18 ms), from just after a tick, mid-cycle, or just
    before the next: every axis stays enabled (nothing judged the late answers a jumping encoder,
    disagreeing encoders or a following error)."""
    m = held_up(preset, side, 1.5 + phase * PERIOD, TIMEOUT - PERIOD)
    assert {n: (a.state, a.fault_reason) for n, a in m.gateway.axes.items()} == \
        {n: (AxisState.ENABLED, None) for n in m.gateway.axes}


@pytest.mark.parametrize("preset", PRESETS)
@pytest.mark.parametrize("side", ["gateway", "emulator"])
def test_a_hold_up_beyond_the_feedback_timeout_faults_every_axis_at_zero_torque(preset, side):
    """Silent feedback where the drives answer SYNC (or are the ones held up); on ODrive, whose
    drives kept sending, the gateway's own loop that did not run for longer than the timeout."""
    m = held_up(preset, side, 1.5 + 0.35 * PERIOD, TIMEOUT + PERIOD)
    expected = "loop did not run" if preset.endswith("odrive") and side == "gateway" else "feedback silent"
    for name, a in m.gateway.axes.items():
        assert a.state == AxisState.FAULT and expected in a.fault_reason, (name, a.fault_reason)
        assert a.torque == 0.0
