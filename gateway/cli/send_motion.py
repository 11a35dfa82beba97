"""lashgate send-motion: a stand-in for the motion software, sending the config's built-in cue:
setpoint datagrams over UDP, or, with input.source = can, SETPOINT frames on the configured bus
(signed in the gateway's session with input.key_file)."""

from __future__ import annotations

import socket
import sys
import threading
import time

import click

from gateway.cli.common import EXIT_OK, Number, config_option, fail_runtime, resolve_config, stop_on_signals


@click.command("send-motion", short_help="Send the built-in motion cue as setpoints (a test motion source).")
@config_option
@click.option("--to", "target", metavar="HOST:PORT", default=None,
              help="Where the service listens (UDP). Default: input.host:input.port of the config.")
@click.option("--rate", type=Number(1.0, 1000.0), default=None,
              help="Setpoints per second. Default: 60 datagrams; input.can_rate frames of each axis.")
@click.option("--duration", "-d", type=Number(min=0.0), default=0.0, show_default=True,
              help="Seconds to send; 0 sends until Ctrl-C.")
@click.option("--format", "fmt", type=click.Choice(["native", "text"]), default="native", show_default=True,
              help="native: lashgate's datagram (rad, sequence numbers); text: stroke fractions as FlyPT "
                   "Mover or SimTools would send them.")
def send_motion(config: str | None, target: str | None, rate: float | None, duration: float, fmt: str) -> None:
    """Send the axes' [axis.NAME.cue] positions to a running service, as motion software would:
    try the setup without a flight simulator (then `lashgate arm`).

    With input.source = can in the config, SETPOINT frames go on its [bus] instead, each axis'
    at input.can_rate; with input.key_file they are signed in the session the gateway's
    heartbeat announces (nothing is sent until one is heard)."""
    from gateway.motion import MotionCue
    from gateway.motion.setpoints import encode_native

    cfg = resolve_config(config)
    host, port = cfg.input.host, cfg.input.port
    key = None
    if cfg.input.key_file:  # the gateway takes only signed setpoints: sign with the same key
        from gateway.runners.udp_input import UdpInputError, load_key

        try:
            key = load_key(cfg.input.key_file)
        except UdpInputError as exc:
            fail_runtime(str(exc))
        if fmt == "text" and cfg.input.source == "udp":
            fail_runtime("input.key_file is set: text datagrams carry no tag; use --format native")
    if cfg.input.source == "can":
        if target:
            raise click.BadParameter("input.source is can: setpoints go on the config's [bus], not to an address",
                                     param_hint="--to")
        _send_frames(cfg, key, rate or cfg.input.can_rate, duration)  # exits
        return
    rate = rate or 60.0
    if target:
        host, _, p = target.rpartition(":")
        try:
            port = int(p)
        except ValueError:
            port = 0
    if not host or not 0 < port < 65536:
        raise click.BadParameter("expected HOST:PORT (or input.port in the config)", param_hint="--to")
    cue = MotionCue(cfg)
    names = list(cfg.axes)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    click.echo(f"lashgate send-motion: {len(names)} axes ({', '.join(names)}) to udp {host}:{port} at {rate:g} Hz, "
               f"{fmt}", err=True)
    t0, seq = time.monotonic(), 0
    stop = threading.Event()
    with stop_on_signals(stop):  # SIGINT or SIGTERM: stop sending, then the summary
        while (not duration or time.monotonic() - t0 < duration) and not stop.is_set():
            t = time.monotonic() - t0
            positions = [cue.reference(n, t).position for n in names]
            if fmt == "native":
                data = encode_native(positions, seq, key)
            else:
                fractions = []
                for n, x in zip(names, positions):
                    m = cfg.axes[n].motion
                    fractions.append(max(-1.0, min(1.0, 2.0 * (x - m.soft_min) / (m.soft_max - m.soft_min) - 1.0)))
                data = (",".join(f"{v:.5f}" for v in fractions) + "\r\n").encode()
            try:
                sock.sendto(data, (host, port))
            except OSError as exc:
                fail_runtime(f"cannot send to {host}:{port}: {exc}")
            seq += 1
            stop.wait(max(0.0, t0 + seq / rate - time.monotonic()))
    click.echo(f"lashgate send-motion: {seq} datagrams sent in {time.monotonic() - t0:.1f} s"
               + (" (stopped by a signal)" if stop.is_set() else ""), err=True)
    sys.exit(EXIT_OK)


def _send_frames(cfg, key: bytes | None, rate: float, duration: float) -> None:
    """SETPOINT frames of the cue on the config's bus, every axis `rate` times a second, until
    `duration` (0: Ctrl-C) or a signal; then the summary."""
    from gateway.motion import MotionCue
    from gateway.runners.bus import BusOpenError
    from gateway.runners.setpoint_frames import send_setpoint_frames

    if cfg.bus.interface == "virtual":
        fail_runtime("the virtual bus reaches only this process: put the service and this sender on "
                     "socketcan (vcan0) or udp_multicast in [bus]")
    cue = MotionCue(cfg)
    names = list(cfg.axes)
    click.echo(f"lashgate send-motion: {len(names)} axes ({', '.join(names)}) as SETPOINT frames on "
               f"{cfg.bus.interface}:{cfg.bus.channel} at {rate:g} Hz, "
               + ("signed in the gateway's session (input.key_file)" if key else "unsigned"), err=True)
    stop = threading.Event()
    t0 = time.monotonic()
    with stop_on_signals(stop):
        try:
            sender = send_setpoint_frames(cfg, lambda t: [cue.reference(n, t).position for n in names], key, rate,
                                          duration or None, stop)
        except BusOpenError as exc:
            fail_runtime(str(exc))
    waited = f"; {sender.waiting} ticks waited for the gateway's session" if key and sender.waiting else ""
    click.echo(f"lashgate send-motion: {sender.sent} frames sent in {time.monotonic() - t0:.1f} s{waited}"
               + (" (stopped by a signal)" if stop.is_set() else ""), err=True)
    if key and not sender.sent:
        fail_runtime("no gateway heartbeat named a session: is the service running on this bus, with "
                     "input.source = can and the same key?")
    sys.exit(EXIT_OK)
