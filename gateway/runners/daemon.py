"""The service: the supervised gateway on its bus in real time, with the motion input, the status
socket and systemd's notify protocol. The only I/O around the sans-I/O SupervisedGateway.

Start: the axes are enabled once every drive has answered and the cabin is brought to its park
position at park speed. Motion follows only after an explicit `arm`. Stop (SIGTERM, SIGINT, the
duration, or a bus that died): park first (bounded in time), then Enable=0 and zero torque for a
few cycles, then exit. A killed daemon sends nothing more, and every drive's own command
watchdog takes it to zero torque within drive.command_timeout.
"""

from __future__ import annotations

import threading
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from gateway.config import MachineConfig
from gateway.machine import CommandRefused, MachineState, SupervisedGateway
from gateway.monitoring.metrics import MetricsBook
from gateway.runners.control_socket import ControlServer
from gateway.runners.metrics_server import MetricsServer
from gateway.runners.realtime import RealTimeRunner
from gateway.runners.sd_notify import Notifier
from gateway.runners.lifecycle import Result, run_lifecycle
from gateway.runners.session import open_log, paced
from gateway.runners.udp_input import UdpListener, load_key

PARK_TIMEOUT_MAX = 30.0  # s: the longest a stop waits for the cabin to park
BEFORE_FAULT = 1.0  # s: the status tells how late the loop ran over this long before a fault


@dataclass
class DaemonResult(Result):
    parked_on_stop: bool = False


def park_timeout(cfg: MachineConfig) -> float:
    stroke = max((a.motion.soft_max - a.motion.soft_min) / a.motion.park_speed for a in cfg.axes.values())
    return min(PARK_TIMEOUT_MAX, stroke + 2.0)


def run_daemon(cfg: MachineConfig, duration: float | None, *, with_emulator: bool, status_socket: str | None,
               log_path: Path | None = None, log_max_bytes: int = 0, stop: threading.Event | None = None,
               progress: Callable[[float, SupervisedGateway], None] | None = None) -> DaemonResult:
    stop = stop or threading.Event()
    key = load_key(cfg.input.key_file) if cfg.input.key_file else None
    core = SupervisedGateway(cfg, key)
    sup = core.supervisor
    notifier = Notifier()
    with ExitStack() as stack:
        stack.callback(notifier.close)
        udp = UdpListener(cfg.input.host, cfg.input.port) if cfg.input.port else None
        if udp is not None:
            stack.callback(udp.close)
        log = open_log(log_path, log_max_bytes) if log_path else None
        if log is not None:
            stack.callback(log.stop)  # flushes: nothing recorded is lost on any stop
        runner = None  # the lifecycle's, once it opened it

        def handle(request: dict) -> dict:
            t = runner.now()
            cmd = request["cmd"]
            actions = {"arm": sup.arm, "park": sup.park, "estop": sup.estop, "reset": sup.reset}
            if cmd == "status":
                return {"ok": True, **status(t)}
            if cmd not in actions:
                return {"ok": False, "error": f"unknown command {cmd!r} (status, arm, park, estop, reset)"}
            try:
                actions[cmd](t)
            except CommandRefused as exc:
                return {"ok": False, "error": str(exc), "state": sup.state.value}
            return {"ok": True, "state": sup.state.value, "reason": sup.reason}

        def status(t: float) -> dict:
            doc = sup.status(t)
            st = runner.stats
            # in simulated time (the built-in emulator) nothing crosses a bus: no latency, and no
            # work after a SYNC, is measured, and the status says so rather than 0 µs
            measured = not paced(cfg, with_emulator)
            lat50, lat99 = st.latency_percentiles(50, 99) if measured else (None, None)
            late50, late99 = st.lateness_percentiles(50, 99)
            job50, job99 = st.job_work.percentiles(50, 99) if measured else (None, None)
            doc["timing"] = {"simulated": not measured, "cycles": st.ticks, "late_cycles": st.late_ticks + st.skipped_ticks,
                             "lateness_p50_s": late50, "lateness_p99_s": late99,
                             "lateness_before_fault_s": fault_lateness,
                             "latency_p50_s": lat50, "latency_p99_s": lat99,
                             "after_sync_work_p50_s": job50, "after_sync_work_p99_s": job99}
            doc["realtime"] = getattr(runner, "realtime", {})
            doc["bus"] = {**st.bus_counters(), **core.gateway.bus_counters()}
            doc["udp"] = {"address": f"{udp.address[0]}:{udp.address[1]}" if udp is not None else None,
                          "source": cfg.input.source}
            return doc

        server = ControlServer(status_socket, handle) if status_socket else None
        if server is not None:
            stack.callback(server.close)
        book = MetricsBook() if cfg.metrics.port else None
        if book is not None:
            metrics = MetricsServer(book, cfg.metrics.host, cfg.metrics.port)
            stack.callback(metrics.close)
        next_publish = 0.0
        # while the machine is in fault: the most a cycle ran late in the BEFORE_FAULT s before it, so
        # that an operator (and a test) tells a host that could not keep the cycle from a drive's fault
        fault_lateness: float | None = None

        def on_tick(t: float) -> None:
            nonlocal next_publish, fault_lateness
            if sup.state != MachineState.FAULT:
                fault_lateness = None
            elif fault_lateness is None:
                fault_lateness = runner.stats.lateness_max_between(t - BEFORE_FAULT, t)
            if udp is not None:
                udp.poll(core.input, t)
            if server is not None:
                server.poll(t)
            if book is not None and t >= next_publish:
                next_publish = t + cfg.metrics.period
                book.publish(status(t), runner.stats.lateness, runner.stats.latency)
            notifier.tick(t, lambda: f"{sup.state.value}: {sup.reason}")
            if progress is not None:
                progress(t, core)

        def start(r) -> None:
            nonlocal runner
            runner = r
            where = f"udp {udp.address[0]}:{udp.address[1]}" if udp is not None else "the bus (SETPOINT frames)"
            notifier.ready(f"{cfg.name}: {len(cfg.axes)} axes at {cfg.cycle_hz:g} Hz, setpoints on {where}")

        parked = False

        def before_stop(r) -> None:
            nonlocal parked
            notifier.stopping()
            parked = _park_before_exit(r, core, cfg, on_tick)

        result = run_lifecycle(cfg, core, with_emulator=with_emulator, duration=duration, stop=stop, log=log,
                               on_tick=on_tick, start=start, before_stop=before_stop,
                               stop_core=lambda t, reason: sup.stop(t, reason))
        return DaemonResult(**vars(result), parked_on_stop=parked)


def _park_before_exit(runner: RealTimeRunner, core: SupervisedGateway, cfg: MachineConfig, on_tick) -> bool:
    sup = core.supervisor
    if sup.state == MachineState.RUNNING:
        sup.park(runner.now())
    if sup.state != MachineState.PARKING:
        return sup.state == MachineState.PARKED
    done = threading.Event()

    def watch(t: float) -> None:
        on_tick(t)
        if sup.state != MachineState.PARKING:
            done.set()

    runner.run(runner.now() + park_timeout(cfg), done, watch)
    return sup.state == MachineState.PARKED
