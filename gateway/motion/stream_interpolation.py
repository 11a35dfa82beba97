"""One axis' target, rebuilt from the motion software's stream as a smooth function of time. Sans-I/O:
samples and their arrival times in, (position, velocity, acceleration) at any time out.

Motion software sends a target 30 to 100 times a second; the controller runs at 500 Hz and feeds
the reference's velocity and acceleration forward. Held from one datagram to the next, the
target is a staircase: whatever follows it (the limited ramp, a low-pass) makes an acceleration
that jumps at every sample, and a feed-forward of it, the torque inverse's anticipation above
all, turns the jumps into torque chatter the pilot feels. Here the samples are instead the
control points of a uniform cubic B-spline:

    x(u) = ((1−u)³·P0 + (3u³ − 6u² + 4)·P1 + (−3u³ + 3u² + 3u + 1)·P2 + u³·P3) / 6,   0 ≤ u < 1,

whose position, velocity and acceleration are continuous (the jerk is piecewise constant). It
stays within the range of its control points, so within the soft limits the samples were held
to, and it follows a sampled motion closely: a sine of period 10 samples comes out 6 % low in
amplitude, one of 30 samples 0.7 %. The price is latency: a segment needs the sample after next,
so the curve runs 2 sample periods behind the newest sample, plus `margin` periods for late
arrivals (at 60 Hz and a margin of 0.25: 37.5 ms).

The clock is the stream's own: arrival times carry the sender's and the network's jitter (and
are rounded to the service's cycle), so the spline runs on a straight line fitted to the recent
arrivals (`StreamClock`), not on them, and its parameter glides onto that line rather than
stepping with it. A sample that comes late (or not at all) is bridged by continuing the last
segment's polynomial for up to BRIDGE periods (never beyond the range of its samples), then the
curve holds still; a lost sample (a gap in the sequence numbers, up to MAX_FILL) is filled in on
the straight line between its neighbours; a longer gap starts the curve again from the sample
that came (the ramp after the interpolation bounds the step).

`HeldTarget` is the stream as it comes: the newest sample, with the speed between the last two
(interpolation = "hold", the least latency and the most chatter).
"""

from __future__ import annotations

from collections import deque

MAX_FILL = 3  # lost samples in a row that are filled in; more start the curve again
BRIDGE = 1.5  # periods the last segment is continued when the next sample is late (or lost)
WINDOW = 128  # arrivals the stream's clock is fitted to
BURST = 3  # samples taken at one moment that restart the stream's clock
TOGETHER = 0.1  # "one moment": within this share of a period
GLIDE = 0.6  # s: the curve's parameter follows the clock's with this time constant (no jumps)
JUMP = 1.0  # sample periods: further off than this, the parameter jumps to the clock's


class StreamClock:
    """When the samples of a steady stream were due, from when they came: the straight line
    through the last WINDOW arrivals against their sample numbers (least squares), whose slope is
    the period and whose value at the newest sample is when it was due. Jitter of σ leaves the
    period within about σ·√(12/WINDOW³) (0.03 % at 60 Hz for 2 ms) and the due time within
    σ·√(4/WINDOW); a change of rate is followed within a window. BURST samples or more taken at one
    moment (queued while the host, the network or the sender stalled, or before the service
    started) say nothing of when they were due: the line starts again from the last of them, and
    the period is kept until the new line gives one."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self.period: float | None = None  # s between samples
        self.last: float | None = None  # when the newest sample was due
        self._arrivals: deque[tuple[int, float]] = deque()  # (sample number, arrival), the window
        self._number = 0
        self._origin = (0, 0.0)  # the sums are of (number, arrival) less this, recomputed every window
        self._sums = [0.0, 0.0, 0.0, 0.0]  # Σk, Σt, Σk², Σk·t
        self._since_rebase = 0
        self._together = 1  # samples taken at the moment of the newest one
        self._before: float | None = None  # the period before the newest moment's samples

    def _add(self, k: int, t: float, sign: float) -> None:
        dk, dt = k - self._origin[0], t - self._origin[1]
        s = self._sums
        s[0] += sign * dk
        s[1] += sign * dt
        s[2] += sign * dk * dk
        s[3] += sign * dk * dt

    def take(self, t: float, count: int = 1) -> None:
        """A sample arrived at t, `count` sample periods after the previous one (more than 1: lost ones between)."""
        self._number += count
        arrivals = self._arrivals
        together = bool(arrivals) and t - arrivals[-1][1] < TOGETHER * (self.period or 0.01)
        if not together:
            self._before = self.period  # the period before a burst that may begin with this sample
        self._together = self._together + 1 if together else 1
        if self._together >= BURST:  # a queue let go at once: start the line again from its last sample
            self.period = self._before
            arrivals.clear()
            self._origin, self._sums, self._since_rebase = (self._number, t), [0.0, 0.0, 0.0, 0.0], 0
            self.last = t
        arrivals.append((self._number, t))
        self._add(self._number, t, 1.0)
        if len(arrivals) > WINDOW:
            self._add(*arrivals.popleft(), -1.0)
        self._since_rebase += 1
        if self._since_rebase >= WINDOW:  # sums afresh about the oldest arrival: no drift, no large numbers
            self._origin, self._sums, self._since_rebase = arrivals[0], [0.0, 0.0, 0.0, 0.0], 0
            for k, a in arrivals:
                self._add(k, a, 1.0)
        n = len(arrivals)
        if n < 2:
            self.last = t
            return
        if n < 3 and self.period is not None:  # just started again: the kept period, from this arrival
            self.last = t
            return
        sk, st, skk, skt = self._sums
        mk, mt = sk / n, st / n
        slope = (skt - n * mk * mt) / (skk - n * mk * mk)
        if slope > 0.0:
            self.period = slope
            self.last = self._origin[1] + mt + slope * (self._number - self._origin[0] - mk)
        elif self.last is None:
            self.last = t


class CubicStream:
    """The samples as the control points of a uniform cubic B-spline on the stream's clock."""

    def __init__(self, margin: float = 0.25):
        if not 0.0 <= margin <= 1.0:
            raise ValueError("the interpolation margin must be within [0, 1] sample periods")
        self.margin = margin
        self.clock = StreamClock()
        self.reset()

    def reset(self) -> None:
        """Forget the stream: the next sample starts a new curve, at rest on it."""
        self._points: deque[float] = deque(maxlen=8)
        self._newest = -1  # index of the newest sample
        self._s: float | None = None  # the curve's parameter (in samples) at _t
        self._t = 0.0
        self.clock.reset()

    @property
    def period(self) -> float | None:
        """s between samples, as the stream's clock finds it (None before it is known)."""
        return self.clock.period

    @property
    def latency(self) -> float | None:
        """s the curve runs behind the newest sample's due time (None before the period is known)."""
        p = self.clock.period
        return None if p is None else (2.0 + self.margin) * p

    def add(self, value: float, t: float, lost: int = 0) -> None:
        """The next sample, which arrived at t; `lost`: how many were lost before it (sequence gaps)."""
        lost = max(0, lost)
        if lost > MAX_FILL:
            self.reset()
            lost = 0
        pts = self._points
        if not pts:
            pts.extend([value] * 4)  # the curve starts at rest on the first sample
            self._newest = 3
            self.clock.take(t)
            return
        last = pts[-1]
        for k in range(1, lost + 1):
            pts.append(last + (value - last) * k / (lost + 1))
        pts.append(value)
        self._newest += lost + 1
        self.clock.take(t, lost + 1)

    def _parameter(self, t: float, period: float, due: float) -> tuple[float, float]:
        """The curve's parameter at t and its rate (per s): advancing at the clock's rate and gliding
        onto the clock's own phase (which steps a little at every arrival) with the time constant GLIDE."""
        target = self._newest - 3.0 - self.margin + (t - due) / period
        s = self._s
        if s is None or abs(target - s - (t - self._t) / period) > JUMP:
            s = target
        elif t > self._t:
            dt = t - self._t
            s += dt / period
            s += min(1.0, dt / GLIDE) * (target - s)
        self._s, self._t = s, max(t, self._t)
        return s, 1.0 / period + (target - s) / GLIDE

    def at(self, t: float) -> tuple[float, float, float]:
        """(position, velocity, acceleration) of the curve at time t. Call it with times that do not go back."""
        pts, clock = self._points, self.clock
        if not pts:
            raise RuntimeError("no sample yet")
        if clock.period is None or clock.period <= 0.0 or clock.last is None:
            return pts[-1], 0.0, 0.0
        s, rate = self._parameter(t, clock.period, clock.last)
        oldest = self._newest - len(pts) + 1
        i = int(s // 1.0)
        if i < oldest:
            return pts[0], 0.0, 0.0
        u = s - i
        if i > self._newest - 3:  # the next sample is late: carry the last segment on, then hold
            u = min(1.0 + BRIDGE, s - (self._newest - 3))
            i = self._newest - 3
        p0, p1, p2, p3 = (pts[i - oldest + k] for k in range(4))
        held = u >= 1.0 + BRIDGE
        w = 1.0 - u
        x = (w * w * w * p0 + (3.0 * u ** 3 - 6.0 * u * u + 4.0) * p1
             + (-3.0 * u ** 3 + 3.0 * u * u + 3.0 * u + 1.0) * p2 + u ** 3 * p3) / 6.0
        if u > 1.0:  # carried on past its samples: never beyond their range (nor the soft limits)
            lo, hi = min(p0, p1, p2, p3), max(p0, p1, p2, p3)
            if not lo <= x <= hi:
                x, held = min(hi, max(lo, x)), True
        if held:
            return x, 0.0, 0.0
        dx = (-w * w * p0 + (3.0 * u * u - 4.0 * u) * p1 + (-3.0 * u * u + 2.0 * u + 1.0) * p2 + u * u * p3) / 2.0
        ddx = w * p0 + (3.0 * u - 2.0) * p1 + (1.0 - 3.0 * u) * p2 + u * p3
        return x, dx * rate, ddx * rate * rate


class HeldTarget:
    """The newest sample as it is, with the speed between the last two (none after a gap longer
    than `timeout`)."""

    def __init__(self, timeout: float):
        self.timeout = timeout
        self.reset()

    def reset(self) -> None:
        self._value: float | None = None
        self._t: float | None = None
        self._velocity = 0.0

    period = None  # not measured
    latency = 0.0

    def add(self, value: float, t: float, lost: int = 0) -> None:
        if self._value is not None and self._t is not None and t > self._t:
            gap = t - self._t
            self._velocity = (value - self._value) / gap if gap <= self.timeout else 0.0
        self._value, self._t = value, t

    def at(self, t: float) -> tuple[float, float, float]:
        if self._value is None:
            raise RuntimeError("no sample yet")
        return self._value, self._velocity, 0.0
