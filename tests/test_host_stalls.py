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

import dataclasses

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


def with_margins(preset: str):
    """The preset with the margins a test on a busy host gives (the cross-process tests' own):
    feedback timeout 100 ms, the drives' command timeout 250 ms."""
    cfg = load_preset(preset)
    axes = {n: dataclasses.replace(a, watchdog=dataclasses.replace(a.watchdog, feedback_timeout=0.1),
                                   drive=dataclasses.replace(a.drive, command_timeout=0.25))
            for n, a in cfg.axes.items()}
    return dataclasses.replace(cfg, axes=axes)


# not the CiA 402 drives held up this long: their TPDOs carry no counter, and the first of a burst
# of 40 late answers cannot be told from a prompt answer after 39 lost ones, so it is timed by the
# last SYNC (docs/architecture.md, "Time bases"); within the default feedback timeout it faults nothing
IN_A_ROW = [(p, side) for p in PRESETS for side in ("gateway", "emulator")
            if (p, side) != ("motion-base-3dof-cia402", "emulator")]


@pytest.mark.parametrize("preset, side", IN_A_ROW)
def test_hold_ups_in_a_row_within_a_longer_feedback_timeout_fault_nothing(preset, side):
    """With a feedback timeout of 100 ms, three hold-ups of 80 ms, 30 ms apart. The axes swing
    between two samples 82 ms apart in a way the speeds at their ends do not tell, and drives held
    up answer 40 SYNCs in a burst. Nothing faults: the encoder step check allows what the axis'
    acceleration can do over a long interval (a·T²/4 beyond the limit, acceleration_bound)."""
    start, length, gap = 1.5, 0.08, 0.03
    m = Machine(with_margins(preset), **{f"{side}_held_up": [(start + k * (length + gap), length) for k in range(3)]})
    m.gateway.enable(0.0)
    m.run(start + 3 * (length + gap) + 0.3)
    assert {n: (a.state, a.fault_reason) for n, a in m.gateway.axes.items()} == \
        {n: (AxisState.ENABLED, None) for n in m.gateway.axes}
