"""Time spent in some methods of a class, for the benchmarks: a context manager that wraps them."""

from __future__ import annotations

import time
from contextlib import contextmanager
from typing import Callable, Iterator


@contextmanager
def time_spent_in(cls: type, names: tuple[str, ...], clock: Callable[[], float] = time.perf_counter) -> Iterator[list]:
    """Yields a one-element list holding the seconds (by `clock`) spent in cls.<names> so far."""
    spent = [0.0]
    originals = {name: getattr(cls, name) for name in names}

    def wrap(f):
        def timed(self, *args, **kwargs):
            c0 = clock()
            try:
                return f(self, *args, **kwargs)
            finally:
                spent[0] += clock() - c0
        return timed

    try:
        for name, f in originals.items():
            setattr(cls, name, wrap(f))
        yield spent
    finally:
        for name, f in originals.items():
            setattr(cls, name, f)
