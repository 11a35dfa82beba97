"""The runner of a session: a core on the configured bus, with the built-in emulator when asked.

`session_runner` gives the runner for a core: on the in-process virtual bus with the built-in
emulator, the two are stepped in lock-step paced by the wall clock (gateway.runners.paced), so a
busy host slows the run instead of faulting it (or, `simulated`, not paced at all: simulated
time as fast as it goes); on any other bus, the real-time runner, with the emulator (when
asked) in its own thread on its own Bus instance, and every watchdog as strict as on hardware.
What a job does with it is the lifecycle's (gateway.runners.lifecycle).
"""

from __future__ import annotations

import sys
import threading
from contextlib import contextmanager
from pathlib import Path

import can

from gateway.config import MachineConfig
from gateway.runners.bus import open_bus
from gateway.runners.paced import PacedRunner
from gateway.runners.realtime import RealTimeRunner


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


def paced(cfg: MachineConfig, with_emulator: bool) -> bool:
    """The built-in emulator on the in-process virtual bus runs paced in lock-step."""
    return with_emulator and cfg.bus.interface == "virtual"


@contextmanager
def session_runner(cfg: MachineConfig, core, with_emulator: bool, log: can.Listener | None = None,
                   simulated: bool = False):
    """(runner, emulator core or None) for this core on the configured bus. `simulated`: with the
    built-in emulator on the virtual bus, run lock-step as fast as it goes, not paced."""
    period = 1.0 / cfg.cycle_hz
    if paced(cfg, with_emulator):
        from emulator.core import EmulatorCore  # numba and the physics only where an emulator runs
        emulator = EmulatorCore(cfg)
        mirror = open_bus(cfg.bus)
        try:
            yield PacedRunner(core, emulator, period, mirror=mirror, log=log, channel=cfg.bus.channel,
                              pace=not simulated), emulator
        finally:
            mirror.shutdown()
        return
    bus = open_bus(cfg.bus)
    try:
        with emulated(cfg, with_emulator) as emulator:
            kernel_sync = None
            master = getattr(core, "gateway", core)  # the gateway inside a job (identify), or the core itself
            if cfg.bus.sync == "kernel" and hasattr(master, "sync_sequence"):  # not `emulate`: drives send no SYNC
                from gateway.runners.kernel_sync import KernelSync
                silence = min(ax.watchdog.feedback_timeout for ax in cfg.axes.values())
                kernel_sync = KernelSync(bus, master.sync_sequence(), period, loss_timeout=silence)
            yield RealTimeRunner(core, bus, period, log=log, channel=cfg.bus.channel, kernel_sync=kernel_sync), emulator
    finally:
        bus.shutdown()


@contextmanager
def emulated(cfg: MachineConfig, with_emulator: bool):
    """The built-in emulator in its own thread on its own Bus (yields it, or None)."""
    if not with_emulator:
        yield None
        return
    from emulator.core import EmulatorCore

    period = 1.0 / cfg.cycle_hz
    switch_interval = sys.getswitchinterval()
    # two real-time loops share one interpreter: hand the GIL over well within a cycle
    # (CPython's default switch interval, 5 ms, is longer than a 2 ms cycle)
    sys.setswitchinterval(min(switch_interval, period / 10))
    emu_stop = threading.Event()
    emu_bus = open_bus(cfg.bus)
    emulator = EmulatorCore(cfg)
    thread = threading.Thread(target=RealTimeRunner(emulator, emu_bus, emulator.tick_period).run, kwargs={"stop": emu_stop},
                              name="lashgate-emulator", daemon=True)
    thread.start()
    try:
        yield emulator
    finally:
        emu_stop.set()
        thread.join(timeout=2.0)
        emu_bus.shutdown()
        sys.setswitchinterval(switch_interval)
