"""lashgate emulate: the emulator alone on the configured bus."""

from __future__ import annotations

import json
import sys
import threading

import click

from gateway.cli.common import EXIT_OK, Number, config_option, fail_runtime, fail_usage, resolve_config, stop_on_signals
from gateway.runners.bus import BusOpenError
from gateway.runners.lifecycle import run_lifecycle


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


def _read_faults(path: str) -> list:
    import tomllib

    from emulator.faults import FaultSpecError, faults_from_tables

    try:
        with open(path, "rb") as fh:
            doc = tomllib.load(fh)
    except OSError as exc:
        raise FaultSpecError(f"{path}: {exc.strerror}") from None
    except tomllib.TOMLDecodeError as exc:
        raise FaultSpecError(f"{path}: not valid TOML: {exc}") from None
    tables = doc.get("fault", [])
    if not isinstance(tables, list) or set(doc) - {"fault"}:
        raise FaultSpecError(f"{path}: expected only [[fault]] tables")
    return faults_from_tables(tables, path)


@click.command(short_help="Run the drive emulator alone on the configured bus.")
@config_option
@click.option("--duration", "-d", type=Number(min=0.0), default=0.0, show_default=True,
              help="Seconds to run; 0 runs until Ctrl-C.")
@click.option("--fault", "faults", metavar="AXIS@SECONDS", multiple=True, callback=_parse_faults,
              help="Latch a drive fault (over-current EMCY) in AXIS at this time; repeatable "
                   "(short for --inject drive_fault:axis=AXIS@SECONDS).")
@click.option("--inject", "specs", metavar="SPEC", multiple=True,
              help="A fault: KIND[:PARAM=VALUE,...][@START[-END]], e.g. loss:p=0.2@5-10, burst:p=0.01,length=8, "
                   "delay:mean=0.002,jitter=0.001, duplicate:p=0.05, reorder:p=0.05, corrupt:p=0.01, dlc:p=0.01, "
                   "stale_alive:axis=front@3, stuck_encoder:axis=front,which=load@3, encoder_jump:axis=front,step=0.02@3, "
                   "drive_fault:axis=front,code=encoder_fault@3, bus_off:axis=front@3-3.5. Repeatable; "
                   "see emulator/faults.py.")
@click.option("--faults", "faults_file", type=click.Path(dir_okay=False), default=None,
              help="A TOML file of [[fault]] tables (kind, start, end and the parameters).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the faults' random draws.")
@click.option("--json", "as_json", is_flag=True, help="Print the final counters as JSON on stdout.")
def emulate(config: str | None, duration: float, faults: list[tuple[str, float]], specs: tuple[str, ...],
            faults_file: str | None, seed: int, as_json: bool) -> None:
    """Run the drive emulator (two-mass drives with backlash) on the configured bus in real time,
    answering SYNC with feedback and following torque commands, until Ctrl-C.

    The virtual interface reaches only this process: to drive it from another process use
    socketcan (vcan0) or udp_multicast in the config's [bus].
    """
    from emulator.core import EmulatorCore
    from emulator.faults import FaultInjector, FaultSpecError, make_fault, parse_fault

    cfg = resolve_config(config)
    if cfg.bus.interface == "virtual":
        click.echo("lashgate emulate: note: the virtual interface reaches only this process; to serve a "
                   "gateway in another process use socketcan (vcan0) or udp_multicast in [bus]", err=True)
    core = EmulatorCore(cfg)
    try:
        schedule = [make_fault("drive_fault", when, axis=axis) for axis, when in faults]
        schedule += [parse_fault(s) for s in specs]
        if faults_file:
            schedule += _read_faults(faults_file)
        injector = FaultInjector(core, schedule, seed) if schedule else None
    except FaultSpecError as exc:
        fail_usage(f"fault injection: {exc}")
    for f in schedule:
        click.echo(f"lashgate emulate: fault scheduled: {f.describe()}", err=True)
    nodes = ", ".join(f"{name} (node {ax.node})" for name, ax in cfg.axes.items())
    click.echo(f"lashgate emulate: {cfg.name} on {cfg.bus.interface}:{cfg.bus.channel}: {nodes}", err=True)
    stop = threading.Event()
    with stop_on_signals(stop):
        try:
            # the drives' side of the lifecycle: no stop of its own, it only stops answering
            result = run_lifecycle(cfg, injector or core, with_emulator=False, duration=duration or None, stop=stop)
        except BusOpenError as exc:
            fail_runtime(str(exc))
    st = result.stats
    click.echo(f"{st.frames_received} frames received, {st.frames_sent} sent, {core.port.bad_frames} bad; "
               f"{st.ticks} ticks, {st.late_ticks + st.skipped_ticks} late (lateness p99 "
               f"{st.lateness_percentiles(99)[0] * 1e6:.0f} µs): a late emulator is not real time; "
               f"{core.late_samples} SYNCs answered with a later state than theirs", err=True)
    for d in core.drives.values():
        click.echo(f"  {d.name}: {d.state.name.lower()}, {d.counters.commands} commands, "
                   f"{d.counters.watchdog_trips} watchdog trips", err=True)
    injected = dict(injector.counts) if injector else {}
    if injected:
        click.echo("  injected: " + ", ".join(f"{k} {v}" for k, v in sorted(injected.items())), err=True)
    if as_json:
        click.echo(json.dumps({"frames_received": st.frames_received, "frames_sent": st.frames_sent,
                               "bad_frames": core.port.bad_frames, "ticks": st.ticks,
                               "late": st.late_ticks + st.skipped_ticks, "late_samples": core.late_samples,
                               "injected": injected,
                               "drives": {d.name: {"state": d.state.name.lower(), "commands": d.counters.commands,
                                                   "watchdog_trips": d.counters.watchdog_trips,
                                                   "command_alive_gaps": d.counters.command_alive_gaps,
                                                   "motor_torque": d.motor_torque,
                                                   "load_position": d.plant.theta_l}
                                          for d in core.drives.values()}}))
    sys.exit(EXIT_OK)
