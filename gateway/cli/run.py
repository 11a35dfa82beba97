"""lashgate run: the main job."""

from __future__ import annotations

import dataclasses
import json
import sys
import threading
import time
from pathlib import Path

import click

from gateway.axis import AxisState
from gateway.cli.common import (
    EXIT_FAILURE, EXIT_OK, check_log_path, config_option, fail_core, fail_runtime, fail_usage, resolve_config, stop_on_signals,
    table,
)
from gateway.core import GatewayCore
from gateway.fieldbus.bus_load import bus_load
from gateway.runners.bus import BusOpenError
from gateway.runners.realtime import CoreFailure
from gateway.runners.session import LogOpenError, SessionResult, paced, run_session


def emulator_note(cfg, with_emulator: bool) -> str:
    """How the emulator runs, for the first line of run and the service."""
    if not with_emulator:
        return ""
    if paced(cfg, with_emulator):
        return " with the built-in emulator, in lock-step paced by the wall clock (a busy host slows it, never faults it)"
    return " with the built-in emulator in its own thread, in real time"


def _error_text(axis, value: float) -> str:
    return f"{value:.3f} rad/s" if axis.speed_loop else f"{value * 1e3:.3f} mrad"


class _Progress:
    """A live status line: rewritten in place on a terminal, a line every few seconds otherwise."""

    def __init__(self, duration: float | None):
        self.duration = duration
        self.tty = sys.stderr.isatty()
        self.every = 0.25 if self.tty else 2.0
        self.next = 0.0

    def __call__(self, t: float, gw: GatewayCore) -> None:
        if t < self.next:
            return
        self.next = t + self.every
        total = f"/{self.duration:g}" if self.duration else ""
        parts = [f"t={t:5.1f}{total} s"]
        for a in gw.axes.values():
            parts.append(f"{a.name} {a.state.value} err {_error_text(a, abs(a.error))} T {a.torque:7.1f} N·m")
        line = " | ".join(parts)
        if self.tty:
            click.echo("\r" + line[:200].ljust(200), nl=False, err=True)
        else:
            click.echo(line, err=True)

    def done(self) -> None:
        if self.tty:
            click.echo("", err=True)


def _summary(result: SessionResult, cfg) -> dict:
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
            "faults": s.fault_reasons,
        }
    return {
        "machine": cfg.name,
        "cycle_hz": cfg.cycle_hz,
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
        "paced": paced(cfg, result.emulator is not None),
        "interrupted": result.interrupted,
        "axes": axes,
    }


def _print_table(summary: dict, gw: GatewayCore) -> None:
    rows = []
    for name, a in summary["axes"].items():
        ax = gw.axes[name]
        rows.append([name, str(a["node"]), a["state"], _error_text(ax, a["rms_error"]),
                     _error_text(ax, a["peak_error"]), f"{a['peak_torque']:.1f}", str(a["commands_sent"]),
                     str(a["feedback_received"]), str(a["missed_cycles"])])
    click.echo(table(["axis", "node", "final state", "rms error", "peak error", "peak torque N·m",
                      "frames sent", "frames received", "missed cycles"], rows))
    b = summary["bus"]
    click.echo(f"\n{summary['cycles']} cycles at {summary['cycle_hz']:g} Hz, {summary['late_cycles']} late "
               f"(lateness p50 {summary['lateness_p50_s'] * 1e6:.0f} µs, p99 {summary['lateness_p99_s'] * 1e6:.0f} µs, "
               f"max {summary['lateness_max_s'] * 1e6:.0f} µs); bus {b['interface']}:{b['channel']} "
               f"{b['frames_sent']} frames sent, {b['frames_received']} received, {b['send_errors']} send errors, "
               f"worst-case load {b['load_worst'] * 100:.0f} %")
    if summary["paced"]:
        click.echo("the built-in emulator ran in lock-step, paced by the wall clock: the host's stalls slowed the "
                   f"run ({summary['late_cycles']} late cycles) instead of reaching the watchdogs")
    else:
        click.echo(f"frame in to command out: p50 {summary['latency_p50_s'] * 1e6:.0f} µs, "
                   f"p99 {summary['latency_p99_s'] * 1e6:.0f} µs, max {summary['latency_max_s'] * 1e6:.0f} µs")
    if b["send_errors"]:
        click.echo(f"send errors: {b['send_errors']} (last: {b['last_send_error']}); the frames were dropped, "
                   "the drives' command watchdogs cover a lasting loss")
    if b["receive_errors"]:
        click.echo(f"receive errors: {b['receive_errors']} (last: {b['last_receive_error']})")
    if b["error_frames"]:
        click.echo(f"bus error frames: {b['error_frames']}, bus-off {b['bus_off']} times (last: {b['last_bus_error']}); "
                   "recovery is the interface's: ip link set DEV type can restart-ms 100")
    faults = {name: a["fault"] for name, a in summary["axes"].items() if a["fault"]}
    for name, reason in faults.items():
        click.echo(f"axis {name}: FAULT: {reason}")
    if any(r.startswith("drive reports Fault") for r in faults.values()):
        click.echo("(a fault latched in a drive is cleared only on request: run again with --reset-faults)")


def _check_bus_budget(cfg) -> None:
    load = bus_load(cfg)
    if load.worst > cfg.bus.load_limit:
        fail_usage(f"{cfg.name}: {len(cfg.axes)} axes at {cfg.cycle_hz:g} Hz need {load.worst * 100:.1f} % of the "
                   f"{cfg.bus.bitrate / 1e6:g} Mbit/s bus (worst-case stuffing), over bus.load_limit "
                   f"{cfg.bus.load_limit * 100:.0f} %: lower cycle_hz to {load.max_rate(cfg.bus.load_limit):.0f} Hz "
                   "or fewer axes fit")


@click.command(short_help="Run the gateway in real time (default: 3-axis machine, built-in emulator).")
@config_option
@click.option("--duration", "-d", type=click.FloatRange(min=0.0), default=None,
              help="Seconds to run; 0 runs until stopped. Default: 10 s on the built-in cue, until stopped "
                   "as a service (with a motion input).")
@click.option("--input-port", type=click.IntRange(0, 65535), default=None,
              help="Run as the service: take setpoints on this UDP port (overrides input.port; 0: the "
                   "built-in cue). The cabin parks on start and follows motion only after `lashgate arm`.")
@click.option("--status-socket", metavar="PATH", default=None,
              help="Service: the Unix socket `lashgate status/arm/park/estop/reset` talk to "
                   "(default: input.status_socket).")
@click.option("--log-max-bytes", type=click.IntRange(min=0), default=0,
              help="With --log: rotate the recording when a file reaches this size (0: one file).")
@click.option("--log", "log_path", type=click.Path(dir_okay=False, writable=True, path_type=Path),
              callback=check_log_path,
              help="Record every frame to this file (.log candump, .asc, .blf, .csv: by its extension).")
@click.option("--emulator/--no-emulator", default=None,
              help="Run the built-in emulator in this process. Default: on for the virtual bus, off otherwise.")
@click.option("--reset-faults", is_flag=True,
              help="Clear faults the drives report (e.g. a watchdog trip left by a killed session) before enabling.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON instead of a table.")
def run(config: str | None, duration: float | None, input_port: int | None, status_socket: str | None,
        log_max_bytes: int, log_path: Path | None, emulator: bool | None, reset_faults: bool,
        as_json: bool) -> None:
    """Run the gateway in real time: enable every axis, follow the built-in motion cue, and
    print a per-axis summary (tracking error, peak torque, frames, late cycles).

    With no options it runs the default 3-axis motion base against the built-in emulator on an
    in-process virtual bus, for 10 s. With --config naming a SocketCAN bus it drives that bus.
    Exits 1 if an axis ended in fault.

    With a motion input (--input-port, or [input] in the config) it is the service: it parks
    the cabin, follows the motion software only after `lashgate arm`, parks on input loss and
    on SIGTERM, and answers `lashgate status/arm/park/estop/reset` on its status socket
    (faults are cleared there with `lashgate reset`; --reset-faults is for the built-in cue).
    """
    cfg = resolve_config(config)
    _check_bus_budget(cfg)
    if input_port is not None:
        cfg = dataclasses.replace(cfg, input=dataclasses.replace(cfg.input, port=input_port))
    with_emulator = cfg.bus.interface == "virtual" if emulator is None else emulator
    if cfg.input.port or cfg.input.source == "can":
        from gateway.cli.service import run_service

        run_service(cfg, duration or None, with_emulator=with_emulator, as_json=as_json, log_path=log_path,
                    log_max_bytes=log_max_bytes, status_socket=status_socket if status_socket is not None
                    else cfg.input.status_socket or None)
        return
    duration = 10.0 if duration is None else duration
    progress = _Progress(duration or None)
    click.echo(f"lashgate: {cfg.name}: {len(cfg.axes)} axes at {cfg.cycle_hz:g} Hz on "
               f"{cfg.bus.interface}:{cfg.bus.channel}" + emulator_note(cfg, with_emulator),
               err=True)
    started = time.monotonic()
    stop = threading.Event()

    with stop_on_signals(stop):
        try:
            result = run_session(cfg, duration or None, with_emulator=with_emulator, log_path=log_path,
                                 progress=None if as_json else progress, stop=stop, reset_faults=reset_faults)
        except (BusOpenError, LogOpenError) as exc:
            fail_runtime(str(exc))
        except CoreFailure as exc:
            fail_core(exc)
    if not as_json:
        progress.done()
    summary = _summary(result, cfg)
    summary["wall_s"] = time.monotonic() - started
    if as_json:
        click.echo(json.dumps(summary, indent=2))
    else:
        _print_table(summary, result.gateway)
        if log_path:
            click.echo(f"frames recorded to {log_path}")
    faulted = any(a.state == AxisState.FAULT for a in result.gateway.axes.values())
    sys.exit(EXIT_FAILURE if faulted else EXIT_OK)
