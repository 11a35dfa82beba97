"""lashgate emulate: the emulator alone on the configured bus."""

from __future__ import annotations

import json
import signal
import sys
import threading

import click

from gateway.cli.common import EXIT_OK, config_option, fail_runtime, fail_usage, resolve_config
from gateway.protocol import ErrorCode
from gateway.runners.bus import BusOpenError, open_bus
from gateway.runners.realtime import RealTimeRunner
from emulator.core import EmulatorCore


def _parse_faults(ctx, param, values) -> list[tuple[str, float]]:
    out = []
    for v in values:
        axis, sep, when = v.partition("@")
        try:
            t = float(when)
        except ValueError:
            t = -1.0
        if not sep or not axis or not t >= 0.0:
            raise click.BadParameter(f"expected AXIS@SECONDS, e.g. front@5, got {v!r}")
        out.append((axis, t))
    return out


@click.command(short_help="Run the drive emulator alone on the configured bus.")
@config_option
@click.option("--duration", "-d", type=click.FloatRange(min=0.0), default=0.0, show_default=True,
              help="Seconds to run; 0 runs until Ctrl-C.")
@click.option("--fault", "faults", metavar="AXIS@SECONDS", multiple=True, callback=_parse_faults,
              help="Latch a drive fault (over-current EMCY) in AXIS at this time; repeatable.")
@click.option("--json", "as_json", is_flag=True, help="Print the final counters as JSON on stdout.")
def emulate(config: str | None, duration: float, faults: list[tuple[str, float]], as_json: bool) -> None:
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
    unknown = [a for a, _ in faults if a not in cfg.axes]
    if unknown:
        bus.shutdown()
        fail_usage(f"--fault: no axis {unknown[0]!r} (axes: {', '.join(cfg.axes)})")
    core = EmulatorCore(cfg)
    runner = RealTimeRunner(core, bus, 1.0 / cfg.cycle_hz)
    pending = sorted(faults, key=lambda f: f[1])

    def inject(t: float) -> None:
        while pending and t >= pending[0][1]:
            axis, _ = pending.pop(0)
            runner.send(core.inject_fault(axis, ErrorCode.OVER_CURRENT, t))
            click.echo(f"lashgate emulate: t={t:.3f} s: fault injected in {axis}", err=True)
    nodes = ", ".join(f"{name} (node {ax.node})" for name, ax in cfg.axes.items())
    click.echo(f"lashgate emulate: {cfg.name} on {cfg.bus.interface}:{cfg.bus.channel}: {nodes}", err=True)
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda signum, frame: stop.set())
    try:
        runner.run(duration or None, stop, inject if pending else None)
    finally:
        bus.shutdown()
    st = runner.stats
    click.echo(f"{st.frames_received} frames received, {st.frames_sent} sent, {core.port.bad_frames} bad; "
               f"{st.ticks} ticks, {st.late_ticks + st.skipped_ticks} late (lateness p99 "
               f"{st.lateness_percentiles(99)[0] * 1e6:.0f} µs): a late emulator is not real time", err=True)
    for d in core.drives.values():
        click.echo(f"  {d.name}: {d.state.name.lower()}, {d.counters.commands} commands, "
                   f"{d.counters.watchdog_trips} watchdog trips", err=True)
    if as_json:
        click.echo(json.dumps({"frames_received": st.frames_received, "frames_sent": st.frames_sent,
                               "bad_frames": core.port.bad_frames, "ticks": st.ticks,
                               "late": st.late_ticks + st.skipped_ticks,
                               "drives": {d.name: {"state": d.state.name.lower(), "commands": d.counters.commands,
                                                   "watchdog_trips": d.counters.watchdog_trips,
                                                   "command_alive_gaps": d.counters.command_alive_gaps,
                                                   "motor_torque": d.motor_torque,
                                                   "load_position": d.plant.theta_l}
                                          for d in core.drives.values()}}))
    sys.exit(EXIT_OK)
