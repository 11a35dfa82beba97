"""The paced lock-step runner (built-in emulator): held to the wall clock, no leap after a stall,
and a core failure cuts every drive. Its clock and sleep are injected, so nothing here is timed."""

from __future__ import annotations

import pytest

from emulator.core import EmulatorCore
from gateway.axis import AxisState
from gateway.config import load_preset
from gateway.core import GatewayCore
from gateway.motion import MotionCue
from gateway.protocol import DriveState
from gateway.runners.paced import PacedRunner
from gateway.runners.realtime import CoreFailure
from tests.test_safety import Exploding

CFG = load_preset("motion-base-3dof")
PERIOD = 1.0 / CFG.cycle_hz


class FakeClock:
    """Wall time that moves only when slept, plus stalls injected at given simulated times."""

    def __init__(self, runner_ref, stalls):
        self.t, self.runner_ref, self.stalls, self.slept = 0.0, runner_ref, dict(stalls), 0.0

    def __call__(self):
        sim = self.runner_ref[0].now() if self.runner_ref else 0.0
        for at in [a for a in self.stalls if sim >= a]:
            self.t += self.stalls.pop(at)
        return self.t

    def sleep(self, s):
        self.slept += s
        self.t += s


def make(stalls=()):
    ref = []
    clock = FakeClock(ref, stalls)
    gw = GatewayCore(CFG, MotionCue(CFG))
    runner = PacedRunner(gw, EmulatorCore(CFG), PERIOD, clock=clock, sleep=clock.sleep)
    ref.append(runner)
    return gw, runner, clock


def test_paced_run_waits_for_the_wall_clock_cycle_by_cycle():
    gw, runner, clock = make()
    gw.enable(0.0)
    runner.run(1.0)
    assert runner.now() == pytest.approx(1.0)
    assert clock.t == pytest.approx(1.0, abs=PERIOD)  # it slept up to each cycle's time
    assert runner.stats.late_ticks == 0 and runner.stats.ticks == pytest.approx(CFG.cycle_hz, abs=2)
    assert all(a.state == AxisState.ENABLED for a in gw.axes.values())


def test_a_host_stall_does_not_leap_simulated_time_nor_fault_anything():
    gw, runner, clock = make(stalls={0.5: 0.4})  # the host freezes for 0.4 s at 0.5 s
    gw.enable(0.0)
    runner.run(1.0)
    assert runner.now() == pytest.approx(1.0)
    assert clock.t == pytest.approx(1.4, abs=2 * PERIOD)  # the run took the stall longer
    assert runner.stats.skipped_ticks >= int(0.4 / PERIOD) - 1 and runner.stats.late_ticks >= 1
    for a in gw.axes.values():
        assert a.state == AxisState.ENABLED, a.fault_reason


def test_a_core_failure_in_paced_lockstep_cuts_every_drive():
    gw, runner, clock = make()
    gw.axes["rear_left"].controller = Exploding(gw.axes["rear_left"].controller, after=50)
    gw.enable(0.0)
    with pytest.raises(CoreFailure, match="in the GatewayCore core: 'a bug in a controller'"):
        runner.run(1.0)
    assert all(d.state == DriveState.DISABLED for d in runner.emulator.drives.values())
    with pytest.raises(CoreFailure):  # it stays failed
        runner.run(2.0)


def test_a_failure_of_the_emulator_is_named_as_the_emulator_s_and_still_cuts_every_drive():
    gw, runner, clock = make()
    drive = runner.emulator.drives[CFG.axes["front"].node]

    def broken(t):
        raise ValueError("a bug in the emulated drive")

    gw.enable(0.0)
    runner.run(0.5)
    drive.feedback = broken
    with pytest.raises(CoreFailure, match="in the EmulatorCore core: a bug in the emulated drive"):
        runner.run(1.0)
    assert all(d.state == DriveState.DISABLED for d in runner.emulator.drives.values())
