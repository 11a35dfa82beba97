"""A real-time session: the gateway on the configured bus, with the built-in emulator when asked.

`session_runner` gives the runner for a core: on the in-process virtual bus with the built-in
emulator, the two are stepped in lock-step paced by the wall clock (gateway.runners.paced), so a
busy host slows the run instead of faulting it; on any other bus, the real-time runner, with the
emulator (when asked) in its own thread on its own Bus instance, and every watchdog as strict as
on hardware. The session enables every axis at the start and, at the end, stops the gateway and
keeps cycling a few periods so the drives receive Enable=0 before it ends.
"""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import can

from gateway.config import MachineConfig
from gateway.core import GatewayCore
from gateway.motion import MotionCue
from gateway.runners.bus import open_bus
from gateway.runners.paced import PacedRunner
from gateway.runners.realtime import RealTimeRunner, RunnerStats
from emulator.core import EmulatorCore

STOP_CYCLES = 5  # cycles of Enable=0 sent after the run, so the drives end disabled
RESET_CYCLES = 5  # cycles to learn the drives' states and send FaultReset before enabling


class LogOpenError(RuntimeError):
    pass


def open_log(path: Path, max_bytes: int = 0) -> can.Listener:
    """python-can's writer for the file's extension (.log candump, .asc, .blf, .csv, ...); with
    max_bytes > 0 a rotating one (the full file is renamed with a timestamp and a count)."""
    try:
        if max_bytes > 0:
            return can.SizedRotatingLogger(str(path), max_bytes=max_bytes)
        return can.Logger(str(path))
    except (OSError, ImportError, ValueError, NotImplementedError) as exc:
        raise LogOpenError(f"cannot write the log {path}: {exc}") from exc


@dataclass
class SessionResult:
    gateway: GatewayCore
    stats: RunnerStats
    emulator: EmulatorCore | None
    interrupted: bool = False


def paced(cfg: MachineConfig, with_emulator: bool) -> bool:
    """The built-in emulator on the in-process virtual bus runs paced in lock-step."""
    return with_emulator and cfg.bus.interface == "virtual"


@contextmanager
def session_runner(cfg: MachineConfig, core, with_emulator: bool, log: can.Listener | None = None):
    """(runner, emulator core or None) for this core on the configured bus."""
    period = 1.0 / cfg.cycle_hz
    if paced(cfg, with_emulator):
        emulator = EmulatorCore(cfg)
        mirror = open_bus(cfg.bus)
        try:
            yield PacedRunner(core, emulator, period, mirror=mirror, log=log, channel=cfg.bus.channel), emulator
        finally:
            mirror.shutdown()
        return
    bus = open_bus(cfg.bus)
    try:
        with emulated(cfg, with_emulator) as emulator:
            yield RealTimeRunner(core, bus, period, log=log, channel=cfg.bus.channel), emulator
    finally:
        bus.shutdown()


@contextmanager
def emulated(cfg: MachineConfig, with_emulator: bool):
    """The built-in emulator in its own thread on its own Bus (yields it, or None)."""
    if not with_emulator:
        yield None
        return
    period = 1.0 / cfg.cycle_hz
    switch_interval = sys.getswitchinterval()
    # two real-time loops share one interpreter: hand the GIL over well within a cycle
    # (CPython's default switch interval, 5 ms, is longer than a 2 ms cycle)
    sys.setswitchinterval(min(switch_interval, period / 10))
    emu_stop = threading.Event()
    emu_bus = open_bus(cfg.bus)
    emulator = EmulatorCore(cfg)
    thread = threading.Thread(target=RealTimeRunner(emulator, emu_bus, period).run, kwargs={"stop": emu_stop},
                              name="lashgate-emulator", daemon=True)
    thread.start()
    try:
        yield emulator
    finally:
        emu_stop.set()
        thread.join(timeout=2.0)
        emu_bus.shutdown()
        sys.setswitchinterval(switch_interval)


def run_session(cfg: MachineConfig, duration: float | None, *, with_emulator: bool,
                log_path: Path | None = None, progress: Callable[[float, GatewayCore], None] | None = None,
                stop: threading.Event | None = None, reset_faults: bool = False) -> SessionResult:
    stop = stop or threading.Event()
    gateway = GatewayCore(cfg, MotionCue(cfg))
    period = 1.0 / cfg.cycle_hz
    log = open_log(log_path) if log_path else None
    try:
        with session_runner(cfg, gateway, with_emulator, log) as (runner, emulator):
            if reset_faults:  # listen first, then clear the faults the drives report, then enable
                runner.run(RESET_CYCLES * period)
                gateway.reset()
                runner.run(2 * RESET_CYCLES * period)
            start = runner.now()
            gateway.enable(start)
            on_tick = (lambda t: progress(t, gateway)) if progress is not None else None
            try:
                runner.run(None if duration is None else start + duration, stop, on_tick)
            except KeyboardInterrupt:
                stop.set()
            interrupted = stop.is_set()
            gateway.stop()
            runner.run(runner.now() + STOP_CYCLES * period)
            return SessionResult(gateway, runner.stats, emulator, interrupted)
    finally:
        if log is not None:
            log.stop()
