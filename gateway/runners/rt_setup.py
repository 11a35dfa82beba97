"""The real-time set-up of the process ([realtime]): SCHED_FIFO, mlockall, CPU affinity, and the
garbage collector kept out of the cycle. Applied once before a session's loop starts and undone
after it; what the host refused is reported, never raised: a run without it is a run with more
jitter, which the watchdogs and `lashgate latency-test` already judge.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import gc
import os
import platform
from contextlib import contextmanager

from gateway.config import MachineConfig

MCL_CURRENT, MCL_FUTURE = 1, 2


def preempt_rt() -> bool:
    try:
        with open("/sys/kernel/realtime") as f:
            if f.read().strip() == "1":
                return True
    except OSError:
        pass
    return "PREEMPT_RT" in platform.version() or "PREEMPT_RT" in platform.release()


class CollectorPacer:
    """gc = quiet: collect the youngest generation every `every` cycles, after the frames are out."""

    def __init__(self, every: int):
        self.every, self._n = every, 0

    def after_cycle(self) -> None:
        self._n += 1
        if self._n >= self.every:
            self._n = 0
            gc.collect(0)


def _why(exc: OSError) -> str:
    if exc.errno in (1, 13):  # EPERM, EACCES
        return "not permitted (needs CAP_SYS_NICE / CAP_IPC_LOCK: the systemd unit grants them, or root)"
    return os.strerror(exc.errno) if exc.errno else str(exc)


@contextmanager
def realtime_setup(cfg: MachineConfig):
    """Yields (report, pacer or None): the report says per setting what was applied or why not."""
    rt = cfg.realtime
    report: dict[str, str] = {"kernel": "PREEMPT_RT" if preempt_rt() else
                              "not PREEMPT_RT: expect wake-ups of a millisecond or more under load"}
    undo = []
    if rt.priority:
        try:
            before = (os.sched_getscheduler(0), os.sched_getparam(0))
            os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(rt.priority))
            report["priority"] = f"SCHED_FIFO {rt.priority}"
            undo.append(lambda: os.sched_setscheduler(0, before[0], before[1]))
        except OSError as exc:
            report["priority"] = f"SCHED_FIFO {rt.priority} refused: {_why(exc)}"
    if rt.lock_memory:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        if libc.mlockall(MCL_CURRENT | MCL_FUTURE) == 0:
            report["lock_memory"] = "all memory locked"
            undo.append(libc.munlockall)
        else:
            report["lock_memory"] = f"mlockall refused: {_why(OSError(ctypes.get_errno(), ''))}"
    if rt.cpus:
        try:
            before_cpus = os.sched_getaffinity(0)
            os.sched_setaffinity(0, set(rt.cpus))
            report["cpus"] = ",".join(str(c) for c in sorted(rt.cpus))
            undo.append(lambda: os.sched_setaffinity(0, before_cpus))
        except OSError as exc:
            report["cpus"] = f"affinity {list(rt.cpus)} refused: {_why(exc)}"
    pacer = None
    if rt.gc == "quiet":
        gc.collect()
        gc.freeze()
        was = gc.isenabled()
        gc.disable()
        pacer = CollectorPacer(rt.gc_every)
        report["gc"] = f"start-up objects frozen, automatic runs off, youngest generation every {rt.gc_every} cycles"

        def restore() -> None:
            gc.unfreeze()
            if was:
                gc.enable()
        undo.append(restore)
    try:
        yield report, pacer
    finally:
        for step in reversed(undo):
            try:
                step()
            except OSError:
                pass
