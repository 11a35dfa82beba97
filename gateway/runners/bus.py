"""Open the configured python-can bus, with an error that says what to do."""

from __future__ import annotations

import can

from gateway.config import BusConfig


class BusOpenError(RuntimeError):
    pass


def open_bus(cfg: BusConfig, **kwargs) -> can.BusABC:
    options = dict(interface=cfg.interface, channel=cfg.channel, **kwargs)
    if cfg.interface not in ("virtual", "socketcan", "udp_multicast"):
        options["bitrate"] = cfg.bitrate
    try:
        bus = can.Bus(**options)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as exc:
        hint = ""
        if cfg.interface == "socketcan":
            hint = (f" (is {cfg.channel} up? e.g. 'ip link set {cfg.channel} type can bitrate "
                    f"{cfg.bitrate} restart-ms 100 && ip link set {cfg.channel} up')")
        elif isinstance(exc, ImportError) or "serial" in str(exc).lower():
            hint = " (serial adapters need pyserial: pip install 'lashgate[serial]')"
        raise BusOpenError(f"cannot open {cfg.interface} bus {cfg.channel!r}: {exc}{hint}") from exc
    if cfg.interface == "socketcan":
        _enlarge_receive_buffer(bus)
    return bus


RECEIVE_BUFFER = 1 << 20  # bytes: a burst of frames must not overflow the socket while a cycle runs
SO_RCVBUFFORCE = 33


def _enlarge_receive_buffer(bus) -> None:
    import socket

    sock = getattr(bus, "socket", None)
    if sock is None:
        return
    for option in (SO_RCVBUFFORCE, socket.SO_RCVBUF):  # the forced one needs CAP_NET_ADMIN
        try:
            sock.setsockopt(socket.SOL_SOCKET, option, RECEIVE_BUFFER)
            return
        except OSError:
            continue
