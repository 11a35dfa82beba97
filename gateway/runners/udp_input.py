"""The UDP listener for motion setpoints: the I/O half of gateway.motion.setpoint_input."""

from __future__ import annotations

import select
import socket

from gateway.motion.setpoint_input import SetpointInput

MAX_DATAGRAM = 2048  # a longer datagram is cut to this and then refused as malformed
MAX_PER_POLL = 256  # bound the work a flood can cause in one cycle


class UdpInputError(RuntimeError):
    pass


class UdpListener:
    def __init__(self, host: str, port: int):
        try:
            self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            self.sock.setblocking(False)
            self.sock.bind((host, port))
        except OSError as exc:
            raise UdpInputError(f"cannot listen for setpoints on udp {host}:{port}: {exc}") from exc
        self.address = self.sock.getsockname()
        self.oversize = 0
        self._ready = select.poll()
        self._ready.register(self.sock, select.POLLIN)

    def poll(self, sink: SetpointInput, t: float) -> int:
        """Feed every datagram waiting now into the sink; returns how many. A cycle without one
        costs a poll(2), not a read that fails and its exception."""
        if not self._ready.poll(0):
            return 0
        n = 0
        while n < MAX_PER_POLL:
            try:
                data, source = self.sock.recvfrom(MAX_DATAGRAM + 1)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            n += 1
            if len(data) > MAX_DATAGRAM:
                self.oversize += 1
                sink.dropped["malformed"] += 1
                continue
            sink.on_datagram(data, t, source[:2])
        return n

    def close(self) -> None:
        self.sock.close()


def load_key(path: str) -> bytes:
    """The shared key of input.key_file: readable by its owner only (mode 0600), not empty."""
    import os
    import stat

    try:
        st = os.stat(path)
        with open(path, "rb") as fh:
            key = fh.read().strip()
    except OSError as exc:
        raise UdpInputError(f"input.key_file {path}: {exc.strerror}") from None
    if st.st_mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise UdpInputError(f"input.key_file {path}: readable by others (mode {stat.S_IMODE(st.st_mode):04o}); "
                            f"chmod 600 {path}")
    if len(key) < 16:
        raise UdpInputError(f"input.key_file {path}: {len(key)} bytes; a key needs at least 16")
    return key
