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
    if cfg.interface in ("socketcan", "udp_multicast"):
        _enlarge_receive_buffer(bus)
    return bus


# bytes: a burst of frames must not overflow the socket while a cycle runs, nor the frames of a host's
# hold-up within the watchdogs' margins (the default 208 KiB holds 256 frames, 51 ms of a 3-axis
# machine at 500 Hz on udp_multicast with its own echoes; this holds some 1,200): a drive that
# never saw a SYNC answers the next one with a counter that says one cycle passed, not several
RECEIVE_BUFFER = 1 << 20
SO_RCVBUFFORCE = 33


def _enlarge_receive_buffer(bus) -> None:
    import socket

    # python-can's SocketCAN bus has it as .socket; its udp_multicast bus keeps it inside (another
    # python-can version may not: then the default buffer stays)
    sock = getattr(bus, "socket", None) or getattr(getattr(bus, "_multicast", None), "_socket", None)
    if not isinstance(sock, socket.socket):
        return
    for option in (SO_RCVBUFFORCE, socket.SO_RCVBUF):  # the forced one needs CAP_NET_ADMIN
        try:
            sock.setsockopt(socket.SOL_SOCKET, option, RECEIVE_BUFFER)
            return
        except OSError:
            continue
