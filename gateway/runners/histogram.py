"""A fixed-memory histogram of durations: O(1) to record, cheap percentiles at any time.

The real-time loops record a lateness every cycle and a latency every reply, for hours. Keeping
every sample grows memory without end, and sorting them for a status request stalls the loop
(90,000 samples a minute take tens of ms to sort, far more on a slow CPU). Bins are 1 µs wide
up to 1 ms, 10 µs wide from there to 50 ms, and from there each 1 % wider than the last, to
about 100 s (a host that fell seconds behind reads so, not 50 ms): 6,665 counters, 53 KB.
Longer durations go to the last bin; the exact maximum is kept.
"""

from __future__ import annotations

import math
from array import array

import numpy as np

_FINE, _FINE_BINS = 1e-6, 1000  # 0 .. 1 ms
_COARSE, _COARSE_BINS = 1e-5, 4900  # 1 .. 50 ms
_LONG_START, _GROWTH, _LONG_BINS = 0.05, 1.01, 765  # 50 ms .. 100 s, each bin 1 % wider
_LOG_GROWTH = math.log(_GROWTH)
_BINS = _FINE_BINS + _COARSE_BINS + _LONG_BINS
_EDGES = np.concatenate([np.arange(_FINE_BINS) * _FINE, _FINE_BINS * _FINE + np.arange(_COARSE_BINS) * _COARSE,
                         _LONG_START * _GROWTH ** np.arange(_LONG_BINS)])


class DurationHistogram:
    def __init__(self):
        self._counts = array("Q", bytes(8 * _BINS))
        self.count = 0
        self.max = 0.0

    def record(self, seconds: float) -> None:
        if seconds < 1e-3:
            i = int(seconds * 1e6) if seconds > 0.0 else 0
        elif seconds < _LONG_START:
            i = min(_FINE_BINS + int((seconds - 1e-3) * 1e5), _FINE_BINS + _COARSE_BINS - 1)
        else:
            i = min(_FINE_BINS + _COARSE_BINS + int(math.log(seconds / _LONG_START) / _LOG_GROWTH), _BINS - 1)
        self._counts[i] += 1
        self.count += 1
        if seconds > self.max:
            self.max = seconds

    def __len__(self) -> int:
        return self.count

    def above(self, seconds: float) -> int:
        """How many durations lay in bins that start at or beyond `seconds`."""
        counts = np.frombuffer(self._counts, dtype=np.uint64)
        return int(counts[_EDGES >= seconds].sum())

    def percentiles(self, *ps: float) -> list[float]:
        """The duration (s, to its bin's start; at most the maximum) at each percentile p."""
        if not self.count:
            return [0.0 for _ in ps]
        cum = np.cumsum(np.frombuffer(self._counts, dtype=np.uint64))
        out = []
        for p in ps:
            rank = min(self.count - 1, int(p / 100.0 * self.count))  # the sorted sample's index
            i = int(np.searchsorted(cum, rank, side="right"))
            out.append(min(float(_EDGES[min(i, _BINS - 1)]), self.max))
        return out

    def cumulative(self, bounds: list[float]) -> list[int]:
        """How many durations lay in bins that start below each bound (a Prometheus bucket's
        count, to the bins' resolution), for ascending bounds."""
        cum = np.cumsum(np.frombuffer(self._counts, dtype=np.uint64))
        return [int(cum[i - 1]) if i else 0 for i in np.searchsorted(_EDGES, bounds, side="left")]

    def total(self) -> float:
        """The sum of the durations, to the bins' resolution (their starts)."""
        counts = np.frombuffer(self._counts, dtype=np.uint64)
        return float(np.dot(counts.astype(float), _EDGES))

