"""lashgate emulate: the emulator alone on the configured bus."""

from __future__ import annotations

import signal
import sys
import threading

import click

from gateway.cli.common import EXIT_OK, config_option, fail_runtime, resolve_config
from gateway.runners.bus import BusOpenError, open_bus
from gateway.runners.realtime import RealTimeRunner
from emulator.core import EmulatorCore


@click.command(short_help="Run the drive emulator alone on the configured bus.")
@config_option
@click.option("--duration", "-d", type=click.FloatRange(min=0.0), default=0.0, show_default=True,
              help="Seconds to run; 0 runs until Ctrl-C.")
def emulate(config: str | None, duration: float) -> None:
    """Run the drive emulator (two-mass drives with backlash) on the configured bus in real time,
    answering SYNC with feedback and following torque commands, until Ctrl-C.

    The virtual interface reaches only this process: to drive it from another process use
    socketcan (vcan0) or udp_multicast in the config's [bus].
    """
    cfg = resolve_config(config)
    try:
        bus = open_bus(cfg.bus)
    except BusOpenError as exc:
        fail_runtime(str(exc))
    if cfg.bus.interface == "virtual":
        click.echo("lashgate emulate: note: the virtual interface reaches only this process; to serve a "
                   "gateway in another process use socketcan (vcan0) or udp_multicast in [bus]", err=True)
    core = EmulatorCore(cfg)
    runner = RealTimeRunner(core, bus, 1.0 / cfg.cycle_hz)
    nodes = ", ".join(f"{name} (node {ax.node})" for name, ax in cfg.axes.items())
    click.echo(f"lashgate emulate: {cfg.name} on {cfg.bus.interface}:{cfg.bus.channel}: {nodes}", err=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    try:
        runner.run(duration or None, stop)
    finally:
        bus.shutdown()
    st = runner.stats
    click.echo(f"{st.frames_received} frames received, {st.frames_sent} sent, {core.port.bad_frames} bad; "
               f"{st.ticks} ticks, {st.late_ticks + st.skipped_ticks} late (lateness p99 "
               f"{st.lateness_percentiles(99)[0] * 1e6:.0f} µs): a late emulator is not real time", err=True)
    for d in core.drives.values():
        click.echo(f"  {d.name}: {d.state.name.lower()}, {d.counters.commands} commands, "
                   f"{d.counters.watchdog_trips} watchdog trips", err=True)
    sys.exit(EXIT_OK)
