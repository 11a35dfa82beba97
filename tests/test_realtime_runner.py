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


@pytest.mark.parametrize("stall", [0.0011, 0.003, 0.0039])
def test_a_stall_of_one_or_two_periods_never_bunches_two_ticks(bus, stall):
    """Late by 0.55 to 1.95 periods, the loop skips to a grid point at least half a period ahead
    rather than ticking twice in a row (two SYNCs a few µs apart)."""
    core = TickRecorder()
    runner = RealTimeRunner(core, bus, PERIOD, clock=ScriptedClock(stall_at=0.05, stall=stall))
    runner.run(0.1)
    steps = np.diff(core.ticks)
    assert steps.min() >= 0.5 * PERIOD - 0.0001 - 1e-12, f"two ticks {steps.min() * 1e3:.2f} ms apart"
    st = runner.stats
    assert st.skipped_ticks >= 1 and st.ticks + st.skipped_ticks == pytest.approx(0.1 / PERIOD, abs=1)


def send_flood(channel: str, count: int) -> None:
    """`count` frames on a virtual bus' channel, outside every protocol ID, waiting for its readers."""
    with can.Bus(interface="virtual", channel=channel, receive_own_messages=False) as sender:
        for n in range(count):
            sender.send(can.Message(arbitration_id=0x700 + n % 8, data=bytes([n % 256]), is_extended_id=False))


class FrameRecorder(TickRecorder):
    def __init__(self):
        super().__init__()
        self.frames: list[float] = []

    def on_frame(self, frame, t):
        self.frames.append(t)
        return []


def test_frames_taken_together_never_hold_up_the_tick(bus):
    """After a frame the runner takes the ones waiting with it without a wait; a flood of them
    (here 500, 50 ms of the clock's reads) still yields to the tick at its deadline, and every
    frame is taken."""
    core = FrameRecorder()
    send_flood("runner-test", 500)
    runner = RealTimeRunner(core, bus, PERIOD, clock=ScriptedClock())
    runner.run(0.1)
    assert len(core.frames) == 500 and runner.stats.frames_received == 500
    steps = np.diff(core.ticks)
    assert core.frames[-1] > 10 * PERIOD, "the flood lasted many periods"
    assert np.all(steps <= PERIOD + 0.0003 + 1e-12), f"a tick held up {steps.max() * 1e3:.2f} ms by the frames"
    assert runner.stats.late_ticks == 0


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
    assert h.percentiles(100)[0] <= 0.3  # to its bin, never above the maximum
    assert DurationHistogram().percentiles(50, 99) == [0.0, 0.0]


def test_the_histogram_reads_a_loop_seconds_behind_as_seconds_to_a_percent():
    """Beyond 50 ms the bins widen by 1 % each: a loop 0.65 s or 7 s behind reads so (it read
    50 ms when the last bin started there)."""
    h = DurationHistogram()
    for s in [0.001] * 40 + [0.65] * 50 + [7.0] * 10:
        h.record(s)
    p50, p95 = h.percentiles(50, 95)
    assert 0.65 / 1.01 <= p50 <= 0.65 and 7.0 / 1.01 <= p95 <= 7.0, (p50, p95)
    assert h.above(0.6) == 60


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


class StallingRecorder:
    """Records the time each frame is handed over at; the first frame holds the loop up `stall` s."""

    def __init__(self, stall, bus_time):
        self.stall, self.bus_time, self.frames = stall, bus_time, []

    def on_tick(self, t):
        return []

    def on_frame(self, frame, t):
        import time
        self.frames.append(t)
        if len(self.frames) == 1:
            time.sleep(self.stall)
        return []


@pytest.mark.parametrize("bus_time", [True, False])
def test_a_bus_time_core_takes_frames_at_their_bus_time_and_the_gateway_at_their_arrival(bus, bus_time):
    """A frame sent while the loop was held up reaches an emulator (bus_time) at the time it was on
    the bus, so its physics answer for that moment; a gateway core sees it when it arrived."""
    import threading
    import time
    stall, sent_after = 0.4, 0.05
    core = StallingRecorder(stall, bus_time)
    sender = can.Bus(interface="virtual", channel="runner-test")
    runner = RealTimeRunner(core, bus, PERIOD)

    def send_two():
        time.sleep(0.1)
        sender.send(can.Message(arbitration_id=0x10, data=b"\x01", is_extended_id=False))
        time.sleep(sent_after)  # the loop is inside its stall now
        sender.send(can.Message(arbitration_id=0x11, data=b"\x02", is_extended_id=False))

    th = threading.Thread(target=send_two)
    th.start()
    runner.run(0.1 + stall + 0.2)
    th.join()
    sender.shutdown()
    assert len(core.frames) == 2
    gap = core.frames[1] - core.frames[0]
    if bus_time:
        assert gap < stall - 0.1, f"taken {gap:.3f} s after the first, it was on the bus {sent_after} s after"
    else:
        assert gap >= stall - 0.01


def test_an_emulator_held_up_answers_every_sync_that_waited_with_the_state_at_that_sync(bus):
    """The emulator's host holds its loop up 150 ms while the gateway goes on sending SYNC and
    three commands every 2 ms: 300 frames wait (more than one drain took once). Once it runs
    again the emulator answers each waiting SYNC with its drives' state at that SYNC (its own
    count of SYNCs answered with a later state stays 0), and none is left unanswered."""
    import threading
    import time

    from emulator.core import EmulatorCore
    from gateway.config import load_preset
    from gateway.protocol import DriveFeedback, Sync, TorqueCommand

    cfg = load_preset("motion-base-3dof")
    core = EmulatorCore(cfg)
    gateway = can.Bus(interface="virtual", channel="runner-test", receive_own_messages=False)
    runner = RealTimeRunner(core, bus, PERIOD)
    stop, syncs = threading.Event(), []

    def send():
        k = 0
        while not stop.is_set():
            frames = [Sync(k % 256)] + [TorqueCommand(ax.node, 0.0, False, False, k % 256) for ax in cfg.axes.values()]
            for f in frames:
                gateway.send(core.codec.encode(f))
            syncs.append(k)
            k += 1
            time.sleep(PERIOD)

    held = []

    def hold_up_once(t):
        if t >= 0.2 and not held:
            held.append(t)
            time.sleep(0.15)

    th = threading.Thread(target=send)
    th.start()
    runner.run(0.6, on_tick=hold_up_once)
    stop.set()
    th.join()
    answers = 0
    while (f := gateway.recv(0.2)) is not None:
        msg = core.codec.decode(f)
        answers += isinstance(msg, DriveFeedback) and msg.node == 1
    gateway.shutdown()
    assert held and core.late_samples == 0, core.late_samples
    assert answers >= len(syncs) - 2, (answers, len(syncs))  # the last SYNCs sent after the run ended
