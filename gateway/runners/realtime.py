"""Real-time runner: one core on a python-can Bus, paced by a monotonic clock.

The loop waits for a frame until the next deadline (FrameIO), feeds every frame to the core and
sends what it returns, then takes the frames that came with it without waiting again; at each
deadline it ticks the core, sends the cycle's frames (the SYNC first), and only then calls the
job's on_tick (input, control socket, notify: their time is measured, and
kept off the SYNC's path). It measures its own lateness (how long after its
deadline each tick ran) and counts send failures (e.g. ENOBUFS, transmit buffer full), receive failures (an
interface that went down) and error frames (bus-off) instead of dying on them; the cores'
watchdogs turn a lasting loss into a fault at zero torque. Core time starts at 0 when run() starts; frames written to the log carry
wall-clock time (epoch seconds), so a recording lines up with the rest of the machine's logs.

A core that models hardware on the bus (the emulator: `bus_time = True`) takes each frame at
the time it was on the bus, its receive timestamp, not when the loop got to it: a real drive
samples at the SYNC and applies a command when it comes, so a loop held up by its host answers
late but with the state the drives had at the SYNC, never with a burst of physics. The
gateway's own core judges by arrival, so its watchdogs stay as strict as the loop is late.

An exception anywhere in the core (or in the tick callback) ends the loop: the runner sends the
core's failsafe frames (every drive at zero torque with Enable=0) for a few cycles, logs the
reason with its traceback, and raises CoreFailure; the command line exits 1.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from typing import Callable

import can

from gateway.runners.frame_io import FrameIO
from gateway.runners.histogram import DurationHistogram
from gateway.runners.kernel_sync import KernelSync, KernelSyncLost
from gateway.runners.node import Core, blamed


DRAIN_LIMIT = 4096  # frames one drain takes at most: more than the socket holds (bus.RECEIVE_BUFFER), so a flood
FAILSAFE_CYCLES = 5  # cycles the failsafe frames are sent after a core raised
MAX_BACKDATE = 1.0  # s: a bus-time core's frame is taken at most this long before its arrival
RECENT_TICKS = 4096  # ticks whose lateness is kept with their moment: 2 s at 2 kHz, for what came before a fault

log = logging.getLogger("lashgate.runner")


class CoreFailure(RuntimeError):
    """A core raised: the runner cut every drive (zero torque, Enable=0) and stopped."""


def cut_drives(core, exc: Exception, deliver: Callable[[list[can.Message], int], None],
               now: Callable[[], float]) -> str:
    """After `core` raised `exc`: log it, hand its failsafe frames (zero torque, Enable=0 for every
    drive) to deliver(frames, cycle) for FAILSAFE_CYCLES cycles, and return the reason."""
    reason = f"{type(exc).__name__} in the {blamed(exc, core)} core: {exc}"
    log.error("core failure, every drive cut to zero torque with Enable=0: %s", reason, exc_info=exc)
    failsafe = getattr(core, "failsafe", None)
    if failsafe is None:
        return reason
    try:
        for cycle in range(FAILSAFE_CYCLES):
            deliver(failsafe(now()), cycle)
    except Exception as again:  # noqa: BLE001: the drives' own watchdogs remain
        log.error("the failsafe frames could not be delivered: %s", again)
    return reason


@dataclass
class RunnerStats:
    ticks: int = 0
    late_ticks: int = 0  # ticks that ran more than late_threshold after their deadline
    skipped_ticks: int = 0  # deadlines passed over entirely because the loop fell over half a period behind
    frames_sent: int = 0
    frames_received: int = 0
    send_errors: int = 0
    last_send_error: str = ""
    receive_errors: int = 0  # bus.recv failures (interface down, ...)
    last_receive_error: str = ""
    error_frames: int = 0  # CAN error frames the interface reported
    bus_off: int = 0  # of them, the controller went bus-off
    kernel_syncs_missed: int = 0  # with the kernel sending SYNC: its SYNCs this process never saw
    cpu_seconds: float = 0.0  # process CPU time (all threads) since the loop started
    last_bus_error: str = ""
    lateness: DurationHistogram = field(default_factory=DurationHistogram)  # s, one per tick
    job_work: DurationHistogram = field(default_factory=DurationHistogram)  # s: the job's callback, after the frames
    latency: DurationHistogram = field(default_factory=DurationHistogram)  # s, frame in (its timestamp) to reply sent
    # (tick moment, lateness) of the last RECENT_TICKS ticks: how late the loop ran just before a moment
    recent_lateness: deque = field(default_factory=lambda: deque(maxlen=RECENT_TICKS))

    def record_lateness(self, t: float, late: float) -> None:
        """A tick at core time `t` that ran `late` s after its moment."""
        self.lateness.record(late)
        self.recent_lateness.append((t, late))

    def lateness_max_between(self, t0: float, t1: float) -> float:
        """The most a tick at a core time in [t0, t1] ran late (s; 0 if none is kept)."""
        return max((late for t, late in self.recent_lateness if t0 <= t <= t1), default=0.0)

    def bus_counters(self) -> dict:
        """Frames and every kind of bus trouble counted, for summaries and the status socket."""
        return {"frames_sent": self.frames_sent, "frames_received": self.frames_received,
                "send_errors": self.send_errors, "last_send_error": self.last_send_error,
                "receive_errors": self.receive_errors, "last_receive_error": self.last_receive_error,
                "error_frames": self.error_frames, "bus_off": self.bus_off, "last_bus_error": self.last_bus_error}

    def lateness_percentiles(self, *ps: float) -> list[float]:
        """Lateness (s) at each percentile p, from one sort of the samples."""
        return self.lateness.percentiles(*ps)

    def latency_percentiles(self, *ps: float) -> list[float]:
        """Frame-in to frame-out latency (s) at each percentile p."""
        return self.latency.percentiles(*ps)


def percentiles(samples, *ps: float) -> list[float]:
    if not samples:
        return [0.0 for _ in ps]
    s = sorted(samples)
    return [s[min(len(s) - 1, int(p / 100.0 * len(s)))] for p in ps]


# SocketCAN error classes (linux/can/error.h), in an error frame's arbitration id
CAN_ERR_TX_TIMEOUT, CAN_ERR_CRTL, CAN_ERR_BUSOFF, CAN_ERR_RESTARTED = 0x001, 0x004, 0x040, 0x100


def describe_error_frame(frame: can.Message) -> str:
    cls = frame.arbitration_id
    parts = [name for bit, name in ((CAN_ERR_BUSOFF, "bus-off"), (CAN_ERR_RESTARTED, "controller restarted"),
                                    (CAN_ERR_CRTL, "controller problem"), (CAN_ERR_TX_TIMEOUT, "tx timeout"))
             if cls & bit]
    return ", ".join(parts) or f"error class 0x{cls:X}"


def keep_records(core, log) -> None:
    """With a recording, have the gateway core note each cycle's references for it."""
    gateway = getattr(core, "gateway", core)
    if log is not None and hasattr(gateway, "records"):
        gateway.records = []


def write_records(core, log, epoch: float, channel) -> None:
    """The references the gateway noted, into the recording only (never on the bus)."""
    gateway = getattr(core, "gateway", core)
    records = getattr(gateway, "records", None)
    if not records:
        return
    for t, frames in records:
        for f in frames:
            f.timestamp, f.is_rx, f.channel = epoch + t, False, channel
            log(f)
    records.clear()


def guarded(runner, loop: Callable[[], None]) -> RunnerStats:
    """Run a runner's loop; any exception of a core in it ends in the runner's failsafe (zero
    torque, Enable=0, every node) and CoreFailure. Returns the runner's statistics."""
    try:
        loop()
    except Exception as exc:  # noqa: BLE001: any failure of a core ends in zero torque
        runner._fail(exc)
        raise CoreFailure(runner.failure) from exc
    runner.stats.cpu_seconds = time.process_time() - runner._cpu0
    return runner.stats


class RealTimeRunner:
    def __init__(self, core: Core, bus: can.BusABC, period: float, *,
                 clock: Callable[[], float] = time.monotonic, log: can.Listener | None = None,
                 channel: str | None = None, kernel_sync: KernelSync | None = None):
        self.core, self.bus, self.period = core, bus, period
        self.io = FrameIO(bus)  # the bus' frames, in and out (straight on the socket on SocketCAN)
        # SYNC from the kernel's broadcast manager: the core ticks on each one (kernel_sync.py)
        self.kernel_sync = kernel_sync
        # with it, the gateway (itself, or inside a job: the master session.py hands the kernel's
        # SYNC to) hears how old each SYNC is when the loop ticks on it
        self._sync_age = getattr(getattr(core, "gateway", core), "sync_age", None) if kernel_sync else None
        self._on_tick: Callable[[float], None] | None = None
        self.channel = channel  # the channel name written to the log
        self.clock, self.log = clock, log
        keep_records(core, log)
        self.late_threshold = 0.2 * period  # a tick later than this counts as late
        self.stats = RunnerStats()
        self.t = 0.0
        self._t0: float | None = None
        self._epoch = 0.0  # wall-clock time at core time 0, for the log
        self._next_tick = 0.0
        self.failure: str | None = None  # why the core failed, once it has
        self.bus_time = bool(getattr(core, "bus_time", False))  # frames at their bus time (see above)
        self._last_frame_t = 0.0
        self._wall_offset = 0.0  # wall-clock time minus core time, read at every tick of a bus-time core
        self._arrival = 0.0  # core time the last frame was taken at, before any backdating
        self._after_tick = getattr(core, "after_tick", None)

    def now(self) -> float:
        """Core time: seconds since the first run() started (0 before it)."""
        return 0.0 if self._t0 is None else self.clock() - self._t0

    def send(self, frames: list[can.Message]) -> None:
        """Send frames a core produced outside its tick (e.g. an injected fault's EMCY) now."""
        self._send(frames, self.now())

    def _send(self, frames: list[can.Message], t: float) -> None:
        for f in frames:
            try:
                self.io.send(f)
            except can.CanError as exc:
                self.stats.send_errors += 1
                self.stats.last_send_error = str(exc)
                continue
            self.stats.frames_sent += 1
            if self.log is not None:
                f.timestamp, f.is_rx, f.channel = self._epoch + t, False, self.channel
                self.log(f)

    def run(self, until: float | None = None, stop: threading.Event | None = None,
            on_tick: Callable[[float], None] | None = None) -> RunnerStats:
        """Run until core time `until` (None: forever) or until `stop` is set.

        The first call starts the core's clock at 0; a later call resumes on the same clock.
        """
        if self._t0 is None:
            if self.kernel_sync is not None:
                from gateway.runners.bus import BusOpenError
                try:
                    self.kernel_sync.start()
                except (RuntimeError, can.CanError, OSError) as exc:
                    raise BusOpenError(f"the kernel cannot send SYNC: {exc}") from exc
            self._t0 = self.clock()
            self._epoch = time.time()
            self._wall_offset = self._epoch
            self._cpu0 = time.process_time()
        if self.failure is not None:
            raise CoreFailure(self.failure)
        if self.kernel_sync is not None:
            return guarded(self, lambda: self._loop_on_kernel_sync(until, stop, on_tick))
        return guarded(self, lambda: self._loop(until, stop, on_tick))

    def _fail(self, exc: Exception) -> None:
        """Cut every drive: the core's failsafe frames, a few times, a cycle apart."""
        def deliver(frames: list[can.Message], cycle: int) -> None:
            if cycle:
                time.sleep(self.period)
            self._send(frames, self.now())

        if self.kernel_sync is not None:  # no SYNC outlives the failure
            self.kernel_sync.stop()
        self.failure = cut_drives(self.core, exc, deliver, self.now)


    def _loop(self, until: float | None, stop: threading.Event | None,
              on_tick: Callable[[float], None] | None) -> None:
        st = self.stats
        self._on_tick = on_tick
        next_tick = self._next_tick
        while True:
            now = self.now()
            if self._done(now, until, stop):
                break
            if now >= next_tick:
                if self.bus_time:
                    self._wall_offset = time.time() - now  # the frames' ages until the next tick (_receive)
                    # every frame on the bus before this moment waits in the socket now: a core in
                    # bus time takes them first, or its tick would carry its physics past a SYNC
                    # still waiting, which it would then answer with a later state than the SYNC's
                    self._drain()
                elif now - next_tick > self.late_threshold:
                    # the loop itself was held up (the host, a slow request): what arrived meanwhile
                    # is taken first, so a core does not judge its peers silent for our delay
                    self._drain()
                    now = self.now()
                self._tick(now, (self.now() if self.bus_time else now) - next_tick)
                next_tick += self.period
                if next_tick < now + 0.5 * self.period:  # late by more than half a period: skip to
                    # the first grid point at least half a period ahead, so two ticks (two SYNCs) never
                    # come closer than that and a stall is never caught up in a burst
                    missed = math.ceil((now + 0.5 * self.period - next_tick) / self.period)
                    st.skipped_ticks += missed
                    next_tick += missed * self.period
                self._next_tick = next_tick  # a later run() resumes here, also after an exception
                continue
            self._receive_together(max(0.0, next_tick - now), next_tick)

    def _loop_on_kernel_sync(self, until: float | None, stop: threading.Event | None,
                             on_tick: Callable[[float], None] | None) -> None:
        """The kernel sends SYNC: wait for frames; each kernel SYNC ticks the core (_tick_on). The
        kernel's silence is judged on the time the loop was listening: a loop held up beyond the
        wait it asked for (its host, a slow tick) excuses that time (KernelSync.excuse), since a
        host that holds up this process may hold up the kernel's timer with it (a virtual machine)."""
        self._on_tick = on_tick
        listen_until = self.now()
        self.kernel_sync.listen(listen_until)
        while True:
            now = self.now()
            if self._done(now, until, stop):
                break
            held = now - listen_until
            if held > self.late_threshold:
                self.kernel_sync.excuse(held)
            if self.kernel_sync.lost(now) is not None:
                # the loop itself may have been held up (the host): the SYNCs that came meanwhile
                # wait in the socket and are taken first, so our own delay is not the kernel's silence
                self._drain()
                lost = self.kernel_sync.lost(self.now())
                if lost is not None:
                    raise KernelSyncLost(lost)
            wait = self.period if until is None else max(0.0, min(self.period, until - now))
            listen_until = self.now() + wait
            self._receive_together(wait, listen_until)  # a kernel SYNC among them ticks the core, in order

    def _tick_on(self, now: float, stamp: float) -> None:
        """A kernel SYNC came: tick the core now, without its own SYNC (the kernel sent it). Its
        lateness is how long after the kernel sent the SYNC the core ticked. Every kernel SYNC is
        a cycle, also those that piled up while the loop was held up: each is followed in the
        queue by the drives' answers to it, so the core takes them in their order (and counts
        how late the answers come, FeedbackTracker.answer_lag_max). The gateway first hears how
        old the cycle's samples are (GatewayCore.sync_age): older than an axis' feedback timeout,
        that axis faults, as its feedback watchdog faults it when the gateway sends SYNC itself
        and its loop stalls that long."""
        age = max(0.0, time.time() - stamp) if stamp else 0.0
        if self._sync_age is not None:
            self._sync_age(age)
        self._tick(now, age, drop=self.kernel_sync.id)
        self.stats.kernel_syncs_missed = self.kernel_sync.missed

    @staticmethod
    def _done(now: float, until: float | None, stop: threading.Event | None) -> bool:
        return (until is not None and now >= until) or (stop is not None and stop.is_set())

    def _tick(self, now: float, late: float, drop: int | None = None) -> None:
        """One cycle of the core at `now`, `late` s after its moment: its frames out (less those of
        ID `drop`), then the job's own work (input, control socket, notify), measured: nothing
        but the core stands between the cycle's moment and its frames."""
        st = self.stats
        st.record_lateness(now, late)
        if late > self.late_threshold:
            st.late_ticks += 1
        self.t = now
        frames = self.core.on_tick(now)
        self._send(frames if drop is None else [f for f in frames if f.arbitration_id != drop], now)
        if self._after_tick is not None:  # the work of the cycle that needs no feedback, now the SYNC is out
            self._after_tick()
        st.ticks += 1
        if self.log is not None:
            write_records(self.core, self.log, self._epoch, self.channel)
        if self._on_tick is not None:
            began = self.now()
            self._on_tick(now)
            st.job_work.record(self.now() - began)

    def _drain(self) -> None:
        """Take the frames waiting, without blocking, until none is (at most DRAIN_LIMIT: a flood).
        After a host held the loop up, that is every frame of the hold-up the socket kept
        (RECEIVE_BUFFER in bus.py), also when the host holds the loop up again while it drains."""
        for _ in range(DRAIN_LIMIT):
            if not self._receive(0.0):
                return

    def _receive_together(self, timeout: float, until: float) -> None:
        """Wait up to `timeout` for a frame, then take those that came with it (the drives answer a
        SYNC together) without a wait, while the last one was taken before core time `until` (the
        tick, or the end of the listening): each a read of the socket, not a clock read and a wait
        as well (which a User-Mode Linux guest traps at 20 to 60 µs a call). A flood so stays time
        the loop spent on its frames, never a hold-up of the next tick."""
        if self._receive(timeout):
            while self._arrival < until and self._receive(0.0):
                pass

    def _receive(self, timeout: float) -> bool:
        """Wait up to `timeout` for one frame and hand it to the core; False if none came."""
        st = self.stats
        try:
            frame = self.io.recv(timeout)
        except (can.CanError, OSError) as exc:  # e.g. the interface went down: count, wait, go on
            st.receive_errors += 1
            st.last_receive_error = str(exc)
            time.sleep(max(0.0, min(self.period, timeout)))
            return False
        if frame is None:
            return False
        t = self._arrival = self.now()
        stamp = frame.timestamp
        if self.bus_time and stamp:
            # the frame's age on the wall clock (the stamp is the wall clock's; the wall clock now is
            # core time plus the offset read at the last tick, one clock read a cycle instead of one
            # a frame), taken back from core time; never before an earlier frame, never by over a second
            age = min(max(self._wall_offset + t - stamp, 0.0), MAX_BACKDATE)
            t = max(t - age, self._last_frame_t)
            self._last_frame_t = t
        st.frames_received += 1
        if frame.is_error_frame:  # the interface's report of a bus problem: counted, said, not fed to the core
            st.error_frames += 1
            st.last_bus_error = describe_error_frame(frame)
            if frame.arbitration_id & CAN_ERR_BUSOFF:
                st.bus_off += 1
            return True
        if self.log is not None:
            frame.timestamp, frame.is_rx, frame.channel = self._epoch + t, True, self.channel
            self.log(frame)
        if self.kernel_sync is not None and self.kernel_sync.take(frame, t, stamp):
            self._tick_on(t, stamp)
            return True
        out = self.core.on_frame(frame, t)
        if out:
            self._send(out, t)
            if stamp:
                st.latency.record(time.time() - stamp)
        return True
