"""The one lifecycle of every job on a bus: `lashgate run`, the service, `identify` and `emulate`.

    open the runner (session_runner: paced lock-step beside the built-in emulator, an unpaced
    lock-step in simulated time, or the real-time runner on a bus)
    → start(runner)               e.g. clear latched drive faults, enable the axes
    → run until the duration, a stop request (SIGINT, SIGTERM, the control socket) or done()
    → before_stop(runner)         e.g. park the cabin, bounded in time
    → stop_core(t, reason)        the supervisor's STOPPING: Enable=0, zero torque, nothing enables
    → STOP_CYCLES more cycles, so the drives receive Enable=0 before the bus closes
    → one Result, and one summary of it (`summary`)

An exception in a core ends the run through the runner's failsafe (zero torque, Enable=0 on
every node) and CoreFailure, whatever the job. A job that is itself a drive (`emulate`) has no
stop_core: it only stops answering.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import Callable

import can

from gateway.config import MachineConfig
from gateway.fieldbus.bus_load import bus_load
from gateway.runners.rt_setup import realtime_setup
from gateway.runners.session import open_log, paced, session_runner

STOP_CYCLES = 5  # cycles of Enable=0 sent after the run, so the drives end disabled
RESET_CYCLES = 5  # cycles to learn the drives' states and send FaultReset before enabling


@dataclass
class Result:
    core: object  # the core the job ran (GatewayCore, SupervisedGateway, Identification, EmulatorCore)
    stats: object  # the runner's RunnerStats
    emulator: object | None  # the built-in emulator's core, when one ran
    interrupted: bool  # a stop request ended the run (not its duration or its own end)
    paced: bool  # lock-step beside the built-in emulator (paced by the wall clock or not)
    realtime: dict = field(default_factory=dict)  # the real-time set-up: what was applied, or why not

    @property
    def gateway(self):
        """The GatewayCore inside the job's core."""
        return getattr(self.core, "gateway", self.core)


def run_lifecycle(cfg: MachineConfig, core, *, with_emulator: bool, duration: float | None,
                  stop: threading.Event | None = None, log: can.Listener | None = None,
                  on_tick: Callable[[float], None] | None = None,
                  start: Callable[[object], None] | None = None,
                  before_stop: Callable[[object], None] | None = None,
                  stop_core: Callable[[float, str], None] | None = None,
                  done: Callable[[], bool] | None = None, simulated: bool = False) -> Result:
    """Run one job through the lifecycle above. `duration` counts from the end of `start`."""
    stop = stop or threading.Event()
    period = 1.0 / cfg.cycle_hz
    with session_runner(cfg, core, with_emulator, log, simulated=simulated) as (runner, emulator), \
            realtime_setup(cfg) as (realtime, pacer):
        runner.realtime = realtime  # what the host granted, for status
        if start is not None:
            start(runner)
        began = runner.now()

        def ticked(t: float) -> None:
            if on_tick is not None:
                on_tick(t)
            if done is not None and done():
                stop.set()
            if pacer is not None:
                pacer.after_cycle()

        try:
            runner.run(None if duration is None else began + duration, stop, ticked)
        except KeyboardInterrupt:
            stop.set()
        finished = done is not None and done()
        interrupted = stop.is_set() and not finished
        if before_stop is not None:
            before_stop(runner)
        if stop_core is not None:
            stop_core(runner.now(), "stop requested" if interrupted else
                      "the job finished" if finished else "the run's duration ended")
            runner.run(runner.now() + STOP_CYCLES * period)
        return Result(core, runner.stats, emulator, interrupted, paced(cfg, with_emulator) or simulated, realtime)


def run_session(cfg: MachineConfig, duration: float | None, *, with_emulator: bool,
                log_path=None, progress: Callable[[float, object], None] | None = None,
                stop: threading.Event | None = None, reset_faults: bool = False, simulated: bool = False) -> Result:
    """`lashgate run` on the built-in cue: enable every axis (after clearing latched drive faults
    when asked), follow the cue for `duration`, stop. `simulated`: in lock-step as fast as it goes."""
    from gateway.core import GatewayCore
    from gateway.motion import MotionCue

    gateway = GatewayCore(cfg, MotionCue(cfg))
    period = 1.0 / cfg.cycle_hz

    def start(runner) -> None:
        if reset_faults:  # listen first, then clear the faults the drives report, then enable
            runner.run(RESET_CYCLES * period)
            gateway.reset()
            runner.run(2 * RESET_CYCLES * period)
        gateway.enable(runner.now())

    log = open_log(log_path) if log_path else None
    try:
        return run_lifecycle(cfg, gateway, with_emulator=with_emulator, duration=duration, stop=stop, log=log,
                             on_tick=(lambda t: progress(t, gateway)) if progress is not None else None,
                             start=start, stop_core=lambda t, reason: gateway.stop(), simulated=simulated)
    finally:
        if log is not None:
            log.stop()


def emulator_note(cfg: MachineConfig, with_emulator: bool) -> str:
    """How the emulator runs, for a job's first line."""
    if not with_emulator:
        return ""
    if paced(cfg, with_emulator):
        return " with the built-in emulator, in lock-step paced by the wall clock (a busy host slows it, never faults it)"
    return " with the built-in emulator in its own thread, in real time"


def summary(result: Result, cfg: MachineConfig) -> dict:
    """The result of a gateway job as data: timing, bus counters and each axis' figures."""
    gw, st = result.gateway, result.stats
    axes = {}
    for name, a in gw.axes.items():
        s = a.stats
        axes[name] = {
            "node": a.node,
            "state": a.state.value,
            "fault": a.fault_reason,
            "controlled_variable": "motor_speed" if a.speed_loop else (
                "load_position" if a.has_load_encoder else "motor_position"),
            "rms_error": s.rms_error,
            "peak_error": s.error_peak,
            "peak_torque": s.peak_torque,
            "commands_sent": s.commands,
            "feedback_received": s.feedback,
            "load_feedback_received": s.load_feedback,
            "missed_cycles": s.missed_cycles,
            "feedback_alive_gaps": s.feedback_alive_gaps,
            "feedback_lost": s.feedback_lost,
            "stale_feedback": s.stale_feedback,
            "feedback_lag_max_cycles": a.feedback_lag_max,
            "faults": s.fault_reasons,
        }
    return {
        "machine": cfg.name,
        "cycle_hz": cfg.cycle_hz,
        # sync "kernel": SYNC from the broadcast manager; lateness is then SYNC sent to cycle run
        "sync": cfg.bus.sync,
        **({"kernel_syncs_missed": st.kernel_syncs_missed} if cfg.bus.sync == "kernel" else {}),
        "bus": {"interface": cfg.bus.interface, "channel": cfg.bus.channel, "load_worst": bus_load(cfg).worst,
                **st.bus_counters(), **gw.bus_counters()},
        "cycles": st.ticks,
        "cpu_per_cycle_s": st.cpu_seconds / st.ticks if st.ticks else 0.0,
        "late_cycles": st.late_ticks + st.skipped_ticks,
        **dict(zip(("lateness_p50_s", "lateness_p99_s"), st.lateness_percentiles(50, 99))),
        "lateness_max_s": st.lateness.max,
        **dict(zip(("latency_p50_s", "latency_p99_s"), st.latency_percentiles(50, 99))),
        "latency_max_s": st.latency.max,
        "emulator": result.emulator is not None,
        "paced": result.paced,
        "interrupted": result.interrupted,
        "realtime": result.realtime,
        "axes": axes,
    }
