"""The host's wake-up jitter at a machine's cycle, before a machine runs (as LinuxCNC's latency
test does): a loop that sleeps until each cycle's deadline, as the real-time runner does, and
records how late it woke. The verdict compares the worst lateness with the watchdogs' margins."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

from gateway.config import MachineConfig
from gateway.runners.histogram import DurationHistogram


@dataclass
class LatencyResult:
    cycles: int
    lateness: DurationHistogram
    period: float
    tightest: tuple[str, float]  # the shortest watchdog time and what it is

    @property
    def late_cycles(self) -> int:
        """Cycles later than 20 % of the period (the runner's own count of late)."""
        return self.lateness.above(0.2 * self.period)

    def verdict(self) -> tuple[bool, str]:
        """(the watchdogs keep a margin, in words): the worst wake-up must stay under half the
        tightest watchdog, or a stall alone would trip it."""
        name, limit = self.tightest
        worst = self.lateness.max
        ok = worst < 0.5 * limit
        words = (f"worst wake-up {worst * 1e3:.2f} ms against {name} {limit * 1e3:.0f} ms: "
                 + ("a margin of " + f"{limit / max(worst, 1e-9):.0f}x" if ok else
                    "NO margin: a stall like this alone would trip it (a PREEMPT_RT kernel, isolated CPUs, "
                    "or longer watchdogs)"))
        return ok, words


def tightest_watchdog(cfg: MachineConfig) -> tuple[str, float]:
    times = []
    for name, ax in cfg.axes.items():
        times.append((f"axis.{name}.watchdog.feedback_timeout", ax.watchdog.feedback_timeout))
        times.append((f"axis.{name}.drive.command_timeout", ax.drive.command_timeout))
    return min(times, key=lambda x: x[1])


def latency_test(cfg: MachineConfig, seconds: float, clock: Callable[[], float] = time.monotonic,
                 sleep: Callable[[float], None] = time.sleep,
                 progress: Callable[[float], None] | None = None) -> LatencyResult:
    period = 1.0 / cfg.cycle_hz
    hist = DurationHistogram()
    start = clock()
    deadline, cycles = start + period, 0
    while deadline - start <= seconds:
        wait = deadline - clock()
        if wait > 0:
            sleep(wait)
        hist.record(max(0.0, clock() - deadline))
        cycles += 1
        if progress is not None and cycles % int(cfg.cycle_hz) == 0:
            progress(deadline - start)
        deadline += period
    return LatencyResult(cycles, hist, period, tightest_watchdog(cfg))
