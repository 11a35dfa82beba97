"""The motion stream rebuilt between samples: a cubic B-spline on the stream's own clock is smooth,
close to the motion and a known latency behind it, stays within its samples' range, fills a lost
sample, starts again after a long gap, comes to rest when the stream stops, and its clock finds
the period through jitter and a change of rate."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from gateway.motion.stream_interpolation import MAX_FILL, WINDOW, CubicStream, HeldTarget, StreamClock

TICK = 0.002  # s: the service's cycle, to which arrivals are rounded
RATE = 60.0


def _play(stream, motion, seconds, rate=RATE, jitter=0.0, seed=1, lose=(), stop_after=None):
    """Samples of motion(due) at `rate`, each arriving at the first tick at least its due time plus a
    random delay up to `jitter`; the stream evaluated every tick. Returns times and (x, v, a) rows."""
    rng = random.Random(seed)
    due, k, deliver, lost = 0.0, 0, 0.0, 0
    times, rows = [], []
    _play.delays = []  # how late each sample arrived
    for i in range(int(seconds / TICK)):
        t = i * TICK
        while t >= deliver and (stop_after is None or due <= stop_after):
            if k in lose:
                lost += 1
            else:
                stream.add(motion(due), t, lost)
                _play.delays.append(t - due)
                lost = 0
            k += 1
            due += 1.0 / rate
            deliver = max(deliver, math.ceil((due + rng.uniform(0.0, jitter)) / TICK - 1e-9) * TICK)
        times.append(t)
        rows.append(stream.at(t))
    return np.array(times), np.array(rows)


def sine(t, amplitude=0.1, hz=0.5):
    return amplitude * math.sin(2.0 * math.pi * hz * t)


@pytest.mark.parametrize("jitter", [0.0, 0.004])
def test_a_sampled_sine_comes_out_smooth_close_and_its_latency_behind(jitter):
    s = CubicStream(margin=0.25)
    t, x = _play(s, sine, 6.0, jitter=jitter)
    keep = t > 1.5
    lag = s.latency + float(np.mean(_play.delays))  # the clock runs on the mean arrival
    assert s.latency == pytest.approx(2.25 / RATE, rel=2e-3)
    w = 2.0 * math.pi * 0.5
    true = 0.1 * np.sin(w * (t - lag))
    assert np.max(np.abs(x[keep, 0] - true[keep])) < 0.003 * 0.1  # 0.3 % of the amplitude
    assert np.max(np.abs(x[keep, 1] - 0.1 * w * np.cos(w * (t[keep] - lag)))) < 0.005 * 0.1 * w
    assert np.max(np.abs(x[keep, 2] + 0.1 * w * w * np.sin(w * (t[keep] - lag)))) < 0.03 * 0.1 * w * w
    # smooth: the acceleration moves a little each cycle (held samples: it would jump every sample)
    peak_a = 0.1 * w * w
    assert np.max(np.abs(np.diff(x[keep, 2]))) < 0.01 * peak_a
    # and the velocity is the position's own rate
    assert np.max(np.abs(np.diff(x[keep, 0]) - 0.5 * (x[keep, 1][1:] + x[keep, 1][:-1]) * TICK)) < 1e-6


def test_the_curve_stays_within_the_range_of_its_samples():
    rng = random.Random(3)
    values = [rng.choice([-0.24, 0.24, rng.uniform(-0.24, 0.24)]) for _ in range(400)]
    s = CubicStream()
    _, x = _play(s, lambda due: values[min(int(round(due * RATE)), len(values) - 1)], 6.0)
    assert np.all(np.abs(x[:, 0]) <= 0.24 + 1e-12)


def test_a_stream_that_stops_at_full_speed_never_goes_past_its_last_sample():
    """Carried on past the last sample (its polynomial would go on 4 mrad further here), the curve
    never leaves its samples' range: a last sample at the soft limit keeps it within the limit."""
    s = CubicStream()
    _, x = _play(s, lambda due: 0.5 * due, 2.0, stop_after=0.47)
    last = 0.5 * 28 / RATE  # the last sample sent (due at 28/60 s)
    assert np.max(x[:, 0]) <= last + 1e-12 and np.max(x[:, 0]) > last - 1e-3
    assert x[-1, 1] == 0.0 and x[-1, 2] == 0.0


def test_a_lost_sample_is_filled_in_on_the_line_between_its_neighbours():
    line = lambda due: 0.05 * due  # noqa: E731
    full = CubicStream()
    _, ref = _play(full, line, 2.0)
    gappy = CubicStream()
    _, x = _play(gappy, line, 2.0, lose=(40,))
    assert np.max(np.abs(x[:, 0] - ref[:, 0])) < 0.01 * 0.05 / RATE  # 1 % of a sample's step


def test_more_lost_samples_than_it_fills_start_the_curve_again_at_rest():
    s = CubicStream()
    for k in range(30):
        s.add(0.01 * k, k / RATE)
    s.add(0.2, 30 / RATE + (MAX_FILL + 1) / RATE, lost=MAX_FILL + 1)
    x, v, a = s.at(30 / RATE + (MAX_FILL + 1) / RATE)
    assert (x, v, a) == (0.2, 0.0, 0.0)


def test_a_stream_that_stops_comes_to_rest_within_its_samples():
    s = CubicStream()
    t, x = _play(s, lambda due: 0.1 * due, 3.0, stop_after=1.0)
    after = t > 1.0 + 4.0 / RATE
    assert np.all(x[after, 1] == 0.0) and np.all(x[after, 2] == 0.0)
    assert np.ptp(x[after, 0]) == 0.0 and x[after, 0][0] <= 0.1 + 1e-12


@pytest.mark.parametrize("rate", [30.0, 60.0, 100.0])
def test_the_clock_finds_the_period_through_jitter_and_a_change_of_rate(rate):
    clock, rng = StreamClock(), random.Random(5)
    t = 0.0
    for _ in range(200):
        clock.take(math.ceil((t + rng.uniform(0.0, 0.003)) / TICK) * TICK)
        t += 1.0 / rate
    assert clock.period == pytest.approx(1.0 / rate, rel=6e-3)
    for _ in range(WINDOW + 8):  # the motion software changes its rate: followed within a window
        clock.take(math.ceil(t / TICK) * TICK)
        t += 1.0 / (1.5 * rate)
    assert clock.period == pytest.approx(1.0 / (1.5 * rate), rel=1e-2)


def test_a_queue_let_go_at_once_does_not_mislead_the_clock():
    """Datagrams queued before the service started (or while the host stalled) arrive in one cycle;
    the clock starts again from the last of them instead of fitting a rate to the burst."""
    clock = StreamClock()
    for _ in range(50):
        clock.take(0.1)
    t = 0.1
    for _ in range(20):
        t += 1.0 / RATE
        clock.take(math.ceil(t / TICK) * TICK)
    assert clock.period == pytest.approx(1.0 / RATE, rel=0.03)
    for _ in range(30):  # and again after a stall of the host, with the period it had
        clock.take(t + 0.5)
    assert clock.period == pytest.approx(1.0 / RATE, rel=0.03) and clock.last == t + 0.5


def test_held_targets_are_the_newest_sample_with_the_speed_between_the_last_two():
    h = HeldTarget(timeout=0.5)
    h.add(0.0, 0.0)
    h.add(0.01, 0.02)
    assert h.at(0.03) == (0.01, pytest.approx(0.5), 0.0)
    h.add(0.02, 1.0)  # after a silence longer than the timeout: no speed
    assert h.at(1.0) == (0.02, 0.0, 0.0)


def test_a_margin_outside_a_period_is_refused():
    with pytest.raises(ValueError, match="margin"):
        CubicStream(margin=1.5)
