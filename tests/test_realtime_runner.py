"""The real-time runner with an injected clock (ticks on the period, a stall counted and skipped,
not bunched), and the duration histogram its statistics keep."""

from __future__ import annotations

import random

import can
import numpy as np
import pytest

from gateway.runners.histogram import DurationHistogram
from gateway.runners.realtime import RealTimeRunner

PERIOD = 0.002


class TickRecorder:
    def __init__(self):
        self.ticks: list[float] = []

    def on_tick(self, t):
        self.ticks.append(t)
        return []

    def on_frame(self, frame, t):
        return []


class ScriptedClock:
    """Advances `step` every read; once, at `stall_at`, jumps by `stall`."""

    def __init__(self, step=0.0001, stall_at=None, stall=0.0):
        self.t, self.step, self.stall_at, self.stall = 100.0, step, stall_at, stall

    def sleep(self, seconds):
        self.t += seconds

    def __call__(self):
        self.t += self.step
        if self.stall_at is not None and self.t - 100.0 >= self.stall_at:
            self.t += self.stall
            self.stall_at = None
        return self.t


@pytest.fixture
def bus():
    b = can.Bus(interface="virtual", channel="runner-test", receive_own_messages=False)
    yield b
    b.shutdown()


def test_ticks_come_on_the_period_of_the_injected_clock(bus):
    core = TickRecorder()
    runner = RealTimeRunner(core, bus, PERIOD, clock=ScriptedClock())
    runner.run(0.1)
    steps = np.diff(core.ticks)
    assert len(core.ticks) == pytest.approx(0.1 / PERIOD, abs=1)
    assert np.all(np.abs(steps - PERIOD) <= 0.0001 + 1e-12)  # one clock step of slack
    assert runner.stats.late_ticks == runner.stats.skipped_ticks == 0
    assert runner.now() >= 0.1


def test_a_stall_is_counted_as_late_and_skipped_ticks_not_bunched(bus):
    core = TickRecorder()
    runner = RealTimeRunner(core, bus, PERIOD, clock=ScriptedClock(stall_at=0.05, stall=0.0101))
    runner.run(0.2)
    st = runner.stats
    assert st.late_ticks == 1
    assert st.skipped_ticks == 5  # the five grid points inside the 10.1 ms stall never tick
    assert st.lateness.max == pytest.approx(0.0101, abs=0.0003)
    steps = np.diff(core.ticks)
    assert steps.min() >= PERIOD - 0.0001 - 1e-12, "ticks after a stall are not bunched to catch up"
    assert len(core.ticks) == pytest.approx(0.2 / PERIOD - 5, abs=1)


def test_the_histogram_percentiles_are_the_samples_to_a_bin():
    rng = random.Random(1)
    samples = [rng.expovariate(1 / 0.0004) for _ in range(20000)] + [0.02, 0.3]
    h = DurationHistogram()
    for s in samples:
        h.record(s)
    for p, got in zip((50, 90, 99), h.percentiles(50, 90, 99)):
        want = float(np.percentile(samples, p, method="lower"))
        width = 1e-6 if want < 1e-3 else 1e-5
        assert abs(got - want) <= width, (p, got, want)  # to a bin (and one sample of rank)
    assert h.max == 0.3 and len(h) == len(samples)
    assert h.percentiles(100)[0] <= 0.3  # beyond 50 ms in the last bin, never above the maximum
    assert DurationHistogram().percentiles(50, 99) == [0.0, 0.0]


def test_the_latency_test_counts_late_wake_ups_and_finds_no_margin_after_a_stall_beyond_half_a_watchdog():
    from gateway.config import load_preset
    from gateway.runners.latency import latency_test

    cfg = load_preset("motion-base-3dof")  # tightest watchdog: feedback_timeout 20 ms
    for stall, ok in ((0.004, True), (0.012, False)):
        clock = ScriptedClock(step=0.0001, stall_at=0.5, stall=stall)
        result = latency_test(cfg, 1.0, clock=clock, sleep=clock.sleep)
        assert result.lateness.max == pytest.approx(stall, abs=0.0005)
        assert result.late_cycles >= 1
        assert result.verdict()[0] is ok, result.verdict()[1]
