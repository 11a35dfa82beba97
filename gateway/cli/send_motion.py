"""lashgate send-motion: a stand-in for the motion software, sending the config's built-in cue."""

from __future__ import annotations

import socket
import sys
import threading
import time

import click

from gateway.cli.common import EXIT_OK, config_option, fail_runtime, resolve_config, stop_on_signals


@click.command("send-motion", short_help="Send the built-in motion cue as setpoint datagrams (a test motion source).")
@config_option
@click.option("--to", "target", metavar="HOST:PORT", default=None,
              help="Where the service listens. Default: input.host:input.port of the config.")
@click.option("--rate", type=click.FloatRange(1.0, 1000.0), default=60.0, show_default=True, help="Datagrams per second.")
@click.option("--duration", "-d", type=click.FloatRange(min=0.0), default=0.0, show_default=True,
              help="Seconds to send; 0 sends until Ctrl-C.")
@click.option("--format", "fmt", type=click.Choice(["native", "text"]), default="native", show_default=True,
              help="native: lashgate's datagram (rad, sequence numbers); text: stroke fractions as FlyPT "
                   "Mover or SimTools would send them.")
def send_motion(config: str | None, target: str | None, rate: float, duration: float, fmt: str) -> None:
    """Send the axes' [axis.NAME.cue] positions to a running service, as motion software would:
    try the setup without a flight simulator (then `lashgate arm`)."""
    from gateway.motion import MotionCue
    from gateway.motion.setpoints import encode_native

    cfg = resolve_config(config)
    host, port = cfg.input.host, cfg.input.port
    key = None
    if cfg.input.key_file:  # the gateway takes only signed datagrams: sign with the same key
        from gateway.runners.udp_input import UdpInputError, load_key

        try:
            key = load_key(cfg.input.key_file)
        except UdpInputError as exc:
            fail_runtime(str(exc))
        if fmt == "text":
            fail_runtime("input.key_file is set: text datagrams carry no tag; use --format native")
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
