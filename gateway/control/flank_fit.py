"""The play from the load encoder by a robust fit of the gear's twist on its two flanks.

In contact on flank s the twist θm − θl is the flank's offset d_s plus the shaft's compliance times
the shaft torque. Here the shaft torque is taken from the load side, where it is what accelerates
the load against its friction and weight: T_L = Ĵl·θ̈l + ĉl·θ̇l + F̂l·sgn θ̇l + Tg(θl). Unlike the
motor-side estimate (Tm − Ĵm·ω̇m), it is near zero in the gap whatever the model's inertia, because
there the load coasts; an error in Ĵl or in the stiffness only scales it, and the fit's compliance
takes the scale:

    θm − θl = d+·[T_L > 0] + d−·[T_L < 0] + c·T_L

The fit is least squares over the last `capacity` samples offered (those beyond the caller's
threshold), less those under `relative` times their rms torque (a strong motion's impacts ring
through the filters near zero torque, where a fixed threshold would take them for contact); then
twice again without the samples lying more than `trim` robust deviations on the gap's side of
their flank's line (the crossings' ends, where the filters blur the corner between flank and gap).
A constant error in T_L moves both offsets alike and leaves the play d+ − d− alone. So a static
torque the model misses (the weight the springs do not carry) is needed only to tell the flanks
apart: `add`'s `offset` moves where a sample's torque is taken as zero (its side, the relative
gate) and is not regressed on. An estimate of it that wanders while it is being learnt would
otherwise leak into the offsets through c, and not alike on both flanks.

Sans-I/O, and bounded per call: `add` stores a sample; a fit is started with `start` and advanced
by `step`, which goes over at most `chunk` samples (some tens of µs of numpy) and says when the fit
is done. Over a window of 10,000 samples a fit takes 50 steps; the caller spreads them over its
cycles, so that no cycle carries the whole fit.
"""

from __future__ import annotations

import math

import numpy as np

SIGMA_PER_MEAN_DEVIATION = math.sqrt(math.pi / 2.0)  # σ of a normal law over its mean |deviation|


class FlankFit:
    def __init__(self, capacity: int, min_samples: int, relative: float = 0.0, trim: float = 2.0,
                 iterations: int = 2, chunk: int = 1024):
        if capacity < 2 * min_samples or min_samples < 3 or chunk < 1:
            raise ValueError("the flank fit needs room for at least min_samples (>= 3) on each flank")
        self.window, self.min_samples, self.relative, self.trim = capacity, min_samples, relative, trim
        self.chunk = chunk
        self._passes = 2 * iterations + 1  # least squares, then (deviation, least squares) per trim
        # room beyond the window for the samples added while a fit goes over it
        size = capacity + self._passes * (capacity // chunk + 1) + 1
        self._size = size
        self._side = np.zeros(size)
        self._torque = np.zeros(size)  # T_L, regressed on
        self._gate = np.zeros(size)  # T_L + offset: what the relative gate compares
        self._twist = np.zeros(size)
        self._n = 0  # samples written so far (the ring's head is _n % size)
        self._t2 = 0.0  # Σ (T + offset)² over the window (for the relative gate)
        self._job: dict | None = None
        self.used = 0  # samples the last fit kept
        self.compliance: float | None = None
        self.result: tuple[float, float] | None = None  # (d+, d−) of the last fit that had both flanks

    def add(self, torque: float, twist: float, offset: float = 0.0) -> None:
        """One sample beyond the caller's threshold, on the flank of the sign of torque + offset:
        `offset` (N·m) is a static torque the model misses, which sorts and gates the sample but is
        not fitted."""
        size = self._size
        if self._n >= self.window:
            leaving = self._gate[(self._n - self.window) % size]
            self._t2 = max(0.0, self._t2 - leaving * leaving)
        i = self._n % size
        gate = torque + offset
        self._side[i], self._torque[i], self._gate[i], self._twist[i] = (1 if gate > 0.0 else -1), torque, gate, twist
        self._t2 += gate * gate
        self._n += 1

    @property
    def busy(self) -> bool:
        return self._job is not None

    def start(self) -> None:
        """Begin a fit over the window as it stands (ignored while one is under way)."""
        if self._job is not None:
            return
        hi = self._n
        lo = max(0, hi - self.window)
        count = hi - lo
        if count < 2 * self.min_samples:
            return
        self._job = {"lo": lo, "hi": hi, "at": lo, "pass": 0, "floor": self.relative * math.sqrt(self._t2 / count),
                     "gate": None, "coef": None, "sums": np.zeros(8), "dev": np.zeros(2)}

    def step(self) -> bool:
        """Go over the next chunk of the fit under way; True when it has just ended (see `result`)."""
        job = self._job
        if job is None:
            return False
        a, b = job["at"], min(job["at"] + self.chunk, job["hi"])
        side, torque, gate, twist = self._slice(a, b)
        keep = np.abs(gate) >= job["floor"]
        if job["gate"] is not None:  # the trim of the fit before: (d+, d−, c, scale)
            plus, minus, c, scale = job["gate"]
            keep &= (twist - np.where(side > 0, plus, minus) - c * torque) * side > -self.trim * scale
        w = keep.astype(float)
        if job["pass"] % 2 == 0:  # least squares: the normal equations' sums
            up = w * (side > 0)
            down = w - up
            job["sums"] += (up.sum(), down.sum(), up @ torque, down @ torque, up @ twist, down @ twist,
                            w @ (torque * torque), w @ (torque * twist))
        else:  # the deviation about the fit just made, over the samples it was made from
            plus, minus, c = job["coef"]
            inward = (twist - np.where(side > 0, plus, minus) - c * torque) * side
            job["dev"] += (w.sum(), w @ np.abs(inward))
        job["at"] = b
        if b < job["hi"]:
            return False
        return self._end_pass(job)

    def _slice(self, a: int, b: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The samples a..b (counted from the first ever written), as views where the ring allows."""
        size = self._size
        i, j = a % size, b % size
        if i < j or b == a:
            return self._side[i:j], self._torque[i:j], self._gate[i:j], self._twist[i:j]
        idx = np.arange(a, b) % size
        return self._side[idx], self._torque[idx], self._gate[idx], self._twist[idx]

    def _end_pass(self, job: dict) -> bool:
        if job["pass"] % 2 == 0:
            solved = _solve(job["sums"], self.min_samples)
            if solved is None:  # a flank has too few samples (or no spread of torque) after the gates
                return self._finish(job)
            job["coef"], job["used"] = solved, int(job["sums"][0] + job["sums"][1])
            if job["pass"] == self._passes - 1:
                return self._finish(job)
        else:
            n, total = job["dev"]
            if n <= 0.0 or total <= 0.0:
                return self._finish(job)
            job["gate"] = (*job["coef"], SIGMA_PER_MEAN_DEVIATION * total / n)
            job["sums"], job["dev"] = np.zeros(8), np.zeros(2)
        job["pass"] += 1
        job["at"] = job["lo"]
        return False

    def _finish(self, job: dict) -> bool:
        self._job = None
        if job["coef"] is not None:
            plus, minus, c = job["coef"]
            self.result, self.compliance, self.used = (plus, minus), c, job["used"]
        return True

    def fit_now(self) -> tuple[float, float] | None:
        """The whole fit at once (for tests and offline use): start, step to the end, the result."""
        self.start()
        while self.busy:
            self.step()
        return self.result


def _solve(sums: np.ndarray, min_samples: int) -> tuple[float, float, float] | None:
    """(d+, d−, c) from the sums: the flanks' offsets eliminated, c from the within-flank covariance."""
    n_up, n_down, t_up, t_down, y_up, y_down, tt, ty = (float(v) for v in sums)
    if n_up < min_samples or n_down < min_samples:
        return None
    stt = tt - t_up * t_up / n_up - t_down * t_down / n_down
    sty = ty - t_up * y_up / n_up - t_down * y_down / n_down
    if stt <= 1e-12 * max(tt, 1e-300):
        return None
    c = sty / stt
    plus, minus = (y_up - c * t_up) / n_up, (y_down - c * t_down) / n_down
    if not all(math.isfinite(v) for v in (plus, minus, c)):
        return None
    return plus, minus, c
