"""lashgate monitor and lashgate record: watch or record a bus."""

from __future__ import annotations

import json
import sys
import threading
import time
from pathlib import Path

import click

from gateway.cli.common import (
    EXIT_OK, Number, check_log_path, config_option, fail_runtime, fail_usage, frames_for, resolve_config, stop_on_signals, table,
)
from gateway.runners.bus import BusOpenError, open_bus


def _fmt(v, scale: float = 1.0, digits: int = 3) -> str:
    return "-" if v is None else f"{v * scale:.{digits}f}"


def _render(doc: dict) -> str:
    rows = [[n, str(a["node"]), a["state"], _fmt(a["position"], 1e3), _fmt(a["load_position"], 1e3),
             _fmt(a["speed"], 1.0, 4), _fmt(a["torque"], 1.0, 1), "-" if a["enable"] is None else str(int(a["enable"])),
             f"{a['feedback_rate']:.0f}", f"{a['command_rate']:.0f}", str(a["alive_gaps"]), str(a["emergencies"])]
            for n, a in doc["axes"].items()]
    head = table(["axis", "node", "state", "motor mrad", "load mrad", "speed rad/s", "torque N·m", "enable",
                  "fb/s", "cmd/s", "alive gaps", "EMCY"], rows)
    return (head + f"\n{doc['frames']} frames in {doc['span_s']:.1f} s ({doc['frame_rate']:.0f}/s), bus load "
            f"{doc['bus_load'] * 100:.1f} %, {doc['foreign']} foreign, {doc['bad']} malformed")


def _refuse_in_process_bus(cfg, what: str) -> None:
    """python-can's virtual bus lives inside one process: with nothing on it in this one, there is
    nothing to watch (a machine running in another process is on another bus)."""
    if cfg.bus.interface == "virtual":
        from can.interfaces import virtual

        with virtual.channels_lock:
            if virtual.channels.get(cfg.bus.channel):
                return  # a session in this process (an embedding, a test) is on it
        fail_usage(f"{cfg.name}: [bus] interface = \"virtual\" is a bus inside one process, so `lashgate {what}` "
                   "would see nothing of a machine running in another; record the run itself (lashgate run "
                   "--log FILE), or put the machine on a shared bus (socketcan vcan0, udp_multicast)")


@click.command(short_help="Live table of every axis on the bus, decoded with the DBC.")
@config_option
@click.option("--duration", "-d", type=Number(min=0.0), default=0.0, show_default=True,
              help="Seconds to watch; 0 watches until Ctrl-C.")
@click.option("--every", type=Number(min=0.05), default=0.5, show_default=True, help="Refresh period (s).")
@click.option("--json", "as_json", is_flag=True, help="At the end, print the last view as JSON.")
def monitor(config: str | None, duration: float, every: float, as_json: bool) -> None:
    """Watch the configured bus: per axis the motor and load positions, speed, the commanded
    torque and enable, the drive state, feedback and command rates, alive-counter gaps and EMCY;
    the frame rate and the measured bus load. Refreshes in place on a terminal, prints a plain
    block every refresh otherwise."""
    from gateway.monitoring.bus_view import BusView

    cfg = resolve_config(config)
    _refuse_in_process_bus(cfg, "monitor")
    view = BusView(cfg)
    try:
        bus = open_bus(cfg.bus)
    except BusOpenError as exc:
        fail_runtime(str(exc))
    tty = sys.stdout.isatty() and not as_json
    stop = threading.Event()
    t0 = time.monotonic()
    next_show = t0 + every
    with stop_on_signals(stop):
        try:
            for frame in frames_for(bus, duration, stop):
                now = time.monotonic()
                if frame is not None:
                    view.on_frame(frame, now - t0)
                if now >= next_show and not as_json:
                    next_show = now + every
                    text = _render(view.snapshot())
                    click.echo(("\x1b[H\x1b[2J" + text) if tty else text + "\n")
        finally:
            bus.shutdown()
    doc = view.snapshot()
    click.echo(json.dumps(doc, indent=2) if as_json else _render(doc))
    sys.exit(EXIT_OK)


@click.command(short_help="Record every frame of the bus to a file (.log, .asc, .blf, .csv, ...).")
@click.argument("file", type=click.Path(dir_okay=False, writable=True, path_type=Path), callback=check_log_path)
@config_option
@click.option("--duration", "-d", type=Number(min=0.0), default=0.0, show_default=True,
              help="Seconds to record; 0 records until Ctrl-C.")
@click.option("--max-bytes", type=click.IntRange(min=0), default=0, help="Rotate the file at this size (0: one file).")
def record(file: Path, config: str | None, duration: float, max_bytes: int) -> None:
    """Record every frame on the configured bus to FILE, in the format its extension names (any
    that python-can writes). The file is flushed and closed on Ctrl-C or SIGTERM: nothing is lost."""
    from gateway.runners.session import LogOpenError, open_log

    cfg = resolve_config(config)
    _refuse_in_process_bus(cfg, "record")
    try:
        log = open_log(file, max_bytes)
    except LogOpenError as exc:
        fail_runtime(str(exc))
    try:
        bus = open_bus(cfg.bus)
    except BusOpenError as exc:
        log.stop()
        fail_runtime(str(exc))
    count, stop = 0, threading.Event()
    with stop_on_signals(stop):
        try:
            for frame in frames_for(bus, duration, stop):
                if frame is not None:
                    frame.channel = cfg.bus.channel
                    log(frame)
                    count += 1
        finally:
            bus.shutdown()
            log.stop()
    click.echo(f"lashgate record: {count} frames from {cfg.bus.interface}:{cfg.bus.channel} to {file}", err=True)
    sys.exit(EXIT_OK)
