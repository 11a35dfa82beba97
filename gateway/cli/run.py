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
    EXIT_FAILURE, EXIT_OK, Number, check_log_path, config_option, fail_core, fail_runtime, fail_usage, resolve_config, stop_on_signals,
)
from gateway.core import GatewayCore
from gateway.fieldbus.bus_load import over_budget
from gateway.runners.bus import BusOpenError
from gateway.runners.realtime import CoreFailure
from gateway.cli.summary import error_text, print_summary
from gateway.runners.lifecycle import emulator_note, run_session, summary
from gateway.runners.session import LogOpenError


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
            parts.append(f"{a.name} {a.state.value} err {error_text(a, abs(a.error))} T {a.torque:7.1f} N·m")
        line = " | ".join(parts)
        if self.tty:
            click.echo("\r" + line[:200].ljust(200), nl=False, err=True)
        else:
            click.echo(line, err=True)

    def done(self) -> None:
        if self.tty:
            click.echo("", err=True)


def _commission_drives(cfg, with_emulator: bool, quiet: bool, wait: float) -> None:
    import logging

    from gateway.commissioning.checks import CommissioningError
    from gateway.runners.commissioning import preflight

    logging.getLogger("canopen").setLevel(logging.ERROR)
    try:
        done = preflight(cfg, with_emulator, wait=wait)
    except CommissioningError as exc:
        fail_runtime(f"{exc} (lashgate drives check tells more; --no-drive-check skips this step)")
    if not quiet:
        for line in done:
            click.echo(f"drives: {line}", err=True)


def _check_bus_budget(cfg) -> None:
    problem = over_budget(cfg)
    if problem is not None:
        fail_usage(f"{cfg.name}: {problem}")


@click.command(short_help="Run the gateway in real time (default: 3-axis machine, built-in emulator).")
@config_option
@click.option("--duration", "-d", type=Number(min=0.0), default=None,
              help="Seconds to run; 0 runs until stopped. Default: 10 s on the built-in cue, until stopped "
                   "as a service (with a motion input).")
@click.option("--input-port", type=click.IntRange(0, 65535), default=None,
              help="Run as the service: take setpoints on this UDP port (overrides input.port; 0: the "
                   "built-in cue). The cabin parks on start and follows motion only after `lashgate arm`.")
@click.option("--status-socket", metavar="PATH", default=None,
              help="Service: the Unix socket `lashgate status/arm/park/estop/reset` talk to "
                   "(default: input.status_socket).")
@click.option("--metrics-port", type=click.IntRange(0, 65535), default=None,
              help="Service: serve Prometheus metrics on this port at metrics.host (overrides metrics.port; "
                   "0: none).")
@click.option("--log-max-bytes", type=click.IntRange(min=0), default=0,
              help="With --log: rotate the recording when a file reaches this size (0: one file).")
@click.option("--log", "log_path", type=click.Path(dir_okay=False, writable=True, path_type=Path),
              callback=check_log_path,
              help="Record every frame to this file (.log candump, .asc, .blf, .csv: by its extension).")
@click.option("--emulator/--no-emulator", default=None,
              help="Run the built-in emulator in this process. Default: on for the virtual bus, off otherwise.")
@click.option("--reset-faults", is_flag=True,
              help="Clear faults the drives report (e.g. a watchdog trip left by a killed session) before enabling.")
@click.option("--drive-check/--no-drive-check", default=True, show_default=True,
              help="CiA 402 drives: check and configure each over SDO, then NMT start, before enabling "
                   "(as lashgate drives check and configure do).")
@click.option("--drive-wait", type=Number(min=0.0), default=10.0, show_default=True, metavar="SECONDS",
              help="With the drive check: how long a drive may take to answer at start (drives powered up "
                   "with the gateway may still be booting); then exit 1 naming it.")
@click.option("--json", "as_json", is_flag=True, help="Print the summary as JSON instead of a table.")
def run(config: str | None, duration: float | None, input_port: int | None, status_socket: str | None,
        metrics_port: int | None, log_max_bytes: int, log_path: Path | None, emulator: bool | None, reset_faults: bool,
        drive_check: bool, drive_wait: float, as_json: bool) -> None:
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
        if cfg.input.source == "can" and input_port:
            fail_usage("--input-port is the UDP input's; this configuration takes SETPOINT frames on the bus "
                       "(input.source = \"can\")")
        cfg = dataclasses.replace(cfg, input=dataclasses.replace(cfg.input, port=input_port))
    if metrics_port is not None:
        cfg = dataclasses.replace(cfg, metrics=dataclasses.replace(cfg.metrics, port=metrics_port))
    with_emulator = cfg.bus.interface == "virtual" if emulator is None else emulator
    if drive_check:
        _commission_drives(cfg, with_emulator, quiet=as_json, wait=drive_wait)
    if cfg.input.port or cfg.input.source == "can":
        from gateway.cli.service import run_service

        run_service(cfg, duration or None, with_emulator=with_emulator, as_json=as_json, log_path=log_path,
                    log_max_bytes=log_max_bytes, status_socket=status_socket if status_socket is not None
                    else cfg.input.status_socket or None)
        return
    if status_socket is not None:
        fail_usage("--status-socket is the service's (with --input-port or [input] port); the built-in cue has none")
    if metrics_port:
        fail_usage("--metrics-port is the service's (with --input-port or [input] port); the built-in cue's run "
                   "prints its summary instead")
    if log_max_bytes and not log_path:
        fail_usage("--log-max-bytes rotates a recording: give --log FILE too")
    if log_max_bytes:
        fail_usage("--log-max-bytes rotates the service's recording (with --input-port); the built-in cue's run "
                   "writes one file")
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
    doc = summary(result, cfg)
    doc["wall_s"] = time.monotonic() - started
    if as_json:
        click.echo(json.dumps(doc, indent=2))
    else:
        print_summary(doc, result.gateway)
        if log_path:
            click.echo(f"frames recorded to {log_path}")
    faulted = any(a.state == AxisState.FAULT for a in result.gateway.axes.values())
    sys.exit(EXIT_FAILURE if faulted else EXIT_OK)
