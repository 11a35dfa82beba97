"""The UDP listener for motion setpoints: the I/O half of gateway.motion.setpoint_input."""

from __future__ import annotations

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

    def poll(self, sink: SetpointInput, t: float) -> int:
        """Feed every datagram waiting now into the sink; returns how many."""
        n = 0
        while n < MAX_PER_POLL:
            try:
                data = self.sock.recv(MAX_DATAGRAM + 1)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            n += 1
            if len(data) > MAX_DATAGRAM:
                self.oversize += 1
                sink.dropped["malformed"] += 1
                continue
            sink.on_datagram(data, t)
        return n

    def close(self) -> None:
        self.sock.close()
