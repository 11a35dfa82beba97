"""Time spent in some methods of a class, for the benchmarks: a context manager that wraps them."""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Callable, Iterator


@contextmanager
def time_spent_in(cls: type, names: tuple[str, ...], clock: Callable[[], float] = time.perf_counter) -> Iterator[list]:
    """Yields a list holding the seconds (by `clock`) spent in cls.<names> so far and the calls
    timed (a float, then an int). What the timing itself costs inside each call's window is in
    that figure: `timer_cost` measures it."""
    spent = [0.0, 0]
    originals = {name: getattr(cls, name) for name in names}

    def wrap(f):
        def timed(self, *args, **kwargs):
            c0 = clock()
            try:
                return f(self, *args, **kwargs)
            finally:
                spent[0] += clock() - c0
                spent[1] += 1
        return timed

    try:
        for name, f in originals.items():
            setattr(cls, name, wrap(f))
        yield spent
    finally:
        for name, f in originals.items():
            setattr(cls, name, f)


class _Probe:
    def nothing(self) -> None:
        return None


def timer_cost(clock: Callable[[], float] = time.perf_counter, calls: int = 20_000, runs: int = 5) -> float:
    """Seconds that time_spent_in counts for a call of a method that does nothing: the clock's own
    cost inside the window, the wrapper's, and a bare Python call (the best of `runs` runs). A
    process clock is a system call (about 0.8 µs on a virtual machine, against 0.08 µs for
    perf_counter): on methods of a few µs it is a share of the figure worth taking off."""
    best = float("inf")
    probe = _Probe()
    for _ in range(runs):
        with time_spent_in(_Probe, ("nothing",), clock) as spent:
            for _ in range(calls):
                probe.nothing()
        best = min(best, spent[0] / spent[1])
    return best
