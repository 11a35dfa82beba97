"""Paced lock-step: a core and the built-in emulator in simulated time, held to the wall clock.

With the built-in emulator on the in-process virtual bus both sides live in one process, so a
stalled host stalls both: the drives' and the gateway's watchdogs would then judge each other
by the host's delays, not by anything on a bus. This runner steps the two cores in lock-step
(the same LockStep the bench uses) one cycle at a time and waits until the wall clock reaches
each cycle's time. When the host stalls, simulated time does not leap to catch up: it goes on
one cycle at a time from where it was, the run takes longer, and the stall is counted
(`skipped_ticks`, lateness). The result is the same on a busy laptop as on a quiet one.

Every frame also goes out on the configured virtual bus (a mirror), so `lashgate monitor` and
`record` in the same process see the session; nothing on that bus is read back.

It offers the RealTimeRunner's interface (run, now, send, stats, failure), so the session and
the service use either.
"""

from __future__ import annotations

import threading
import time
from typing import Callable

import can

from gateway.runners.lockstep import LockStep
from gateway.runners.node import Core
from gateway.runners.realtime import CoreFailure, RunnerStats, cut_drives, guarded, keep_records, write_records

class PacedRunner:
    def __init__(self, core: Core, emulator: Core, period: float, *, mirror: can.BusABC | None = None,
                 clock: Callable[[], float] = time.monotonic, sleep: Callable[[float], None] = time.sleep,
                 log: can.Listener | None = None, channel: str | None = None, pace: bool = True):
        self.core, self.emulator, self.period = core, emulator, period
        self.pace = pace  # False: simulated time as fast as it goes (no waiting, nothing late)
        self.mirror, self.clock, self.sleep, self.log, self.channel = mirror, clock, sleep, log, channel
        self.stats = RunnerStats()
        self.late_threshold = 0.2 * period
        self.failure: str | None = None
        self.lockstep = LockStep()
        self._gw = self.lockstep.add(core, period)
        self.lockstep.add(emulator, getattr(emulator, "tick_period", period), phase=period / 2)
        self.lockstep.trace = self._trace
        keep_records(core, log)
        self._wall0: float | None = None  # wall time at simulated time 0 (moves on after a stall)
        self._epoch = 0.0
        self._cpu0 = 0.0

    def now(self) -> float:
        """Simulated time (s); it follows the wall clock but never leaps over a stall."""
        return self.lockstep.t

    def send(self, frames: list[can.Message]) -> None:
        self.lockstep.send(self._gw, frames, self.now())

    def _trace(self, t: float, sender: int, frame: can.Message) -> None:
        st = self.stats
        if sender == self._gw:
            st.frames_sent += 1
        else:
            st.frames_received += 1
        if self.mirror is not None:
            try:
                self.mirror.send(frame)
            except can.CanError as exc:
                st.send_errors += 1
                st.last_send_error = str(exc)
        if self.log is not None:
            copy = can.Message(arbitration_id=frame.arbitration_id, data=frame.data, dlc=frame.dlc,
                               is_extended_id=frame.is_extended_id, timestamp=self._epoch + t,
                               is_rx=sender != self._gw, channel=self.channel)
            self.log(copy)

    def run(self, until: float | None = None, stop: threading.Event | None = None,
            on_tick: Callable[[float], None] | None = None) -> RunnerStats:
        """Run until simulated time `until` (None: forever) or until `stop` is set."""
        st = self.stats
        if self._wall0 is None:
            self._wall0, self._epoch, self._cpu0 = self.clock(), time.time(), time.process_time()
        if self.failure is not None:
            raise CoreFailure(self.failure)
        ls, period = self.lockstep, self.period

        def ticked(idx: int, t: float) -> None:
            if idx == self._gw:
                if self.log is not None:  # the cycle before this one's, noted by its last tick
                    write_records(self.core, self.log, self._epoch, self.channel)
                st.ticks += 1
                if on_tick is not None:
                    on_tick(t)

        def loop() -> None:
            while (until is None or ls.t < until - 1e-9) and not (stop is not None and stop.is_set()):
                target = ls.t + period if until is None else min(ls.t + period, until)
                if not self.pace:
                    ls.run_until(target, ticked)
                    continue
                wait = self._wall0 + target - self.clock()
                if wait > 0.0:
                    self.sleep(wait)
                late = -wait if wait < 0.0 else 0.0
                st.record_lateness(target, late)
                if late > self.late_threshold:
                    st.late_ticks += 1
                if late > period:  # the host stalled: simulated time goes on from here, it does not leap
                    st.skipped_ticks += int(late / period)
                    self._wall0 += late
                ls.run_until(target, ticked)

        return guarded(self, loop)

    def _fail(self, exc: Exception) -> None:
        t0 = self.now()

        def deliver(frames: list[can.Message], cycle: int) -> None:
            for frame in frames:
                self._trace(t0, self._gw, frame)
                self.emulator.on_frame(frame, t0 + cycle * self.period)

        self.failure = cut_drives(self.core, exc, deliver, self.now)
