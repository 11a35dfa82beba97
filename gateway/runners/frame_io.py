"""The frames of one python-can bus, in and out, for the real-time runner.

python-can opens, configures and closes the bus. On SocketCAN its `recv` and `send` poll the
socket with `select` and read the clock for every frame, before the one system call that moves
the frame: on a host that costs a few µs, but a User-Mode Linux guest (the vcan lane of the tests)
traps every system call, at 20 to 60 µs each, and a 3-axis cycle moves ten frames each way. So on
a SocketCAN bus without software filters, frames are read and written on the bus's own socket,
made non-blocking, with python-can's own frame packing and parsing (`build_can_frame`,
`capture_message`); a wait for a frame (a positive timeout) is one `select` on that socket, without
the clock read python-can's `recv` adds to it. Every other interface, and a bus with filters
python-can applies itself, goes through `recv` and `send`.
"""

from __future__ import annotations

import errno
import select

import can

_WOULD_BLOCK = (errno.EAGAIN, errno.EWOULDBLOCK)


def _raw_socket(bus: can.BusABC):
    """The socket of a python-can SocketCAN bus that can be read and written directly, or None."""
    try:
        from can.interfaces.socketcan.socketcan import SocketcanBus
    except ImportError:  # pragma: no cover - python-can without its SocketCAN module (not Linux)
        return None
    if not isinstance(bus, SocketcanBus) or not getattr(bus, "channel", ""):
        return None
    if bus.filters and not getattr(bus, "_is_filtered", False):
        return None  # python-can filters in software: its recv must see every frame
    return getattr(bus, "socket", None)


class FrameIO:
    def __init__(self, bus: can.BusABC):
        self.bus = bus
        self._socket = _raw_socket(bus)
        if self._socket is not None:
            from can.interfaces.socketcan.socketcan import build_can_frame, capture_message

            self._build, self._capture = build_can_frame, capture_message
            # python-can's own recv and send select before they read or write, so they work on it as before
            self._socket.setblocking(False)

    @property
    def direct(self) -> bool:
        """Frames go straight to and from the socket (SocketCAN), not through recv and send."""
        return self._socket is not None

    def send(self, msg: can.Message) -> None:
        """Send one frame now; can.CanOperationError if the interface cannot take it (its transmit
        queue full, the interface down), as python-can's send raises."""
        if self._socket is None:
            self.bus.send(msg)
            return
        data = self._build(msg)
        try:
            sent = self._socket.send(data)
        except OSError as error:
            if error.errno in _WOULD_BLOCK or error.errno == errno.ENOBUFS:
                raise can.CanOperationError("Transmit buffer full", error.errno) from error
            raise can.CanOperationError(f"Failed to transmit: {error.strerror}", error.errno) from error
        if sent != len(data):
            raise can.CanOperationError("Transmit buffer full")

    def recv(self, timeout: float) -> can.Message | None:
        """The next frame, waiting up to `timeout` s for one (0: only one already waiting), or None."""
        if self._socket is None:
            return self.bus.recv(timeout=timeout)
        if timeout > 0.0:
            try:
                ready, _, _ = select.select([self._socket], [], [], timeout)
            except OSError as error:  # as python-can's recv raises it (the interface went down)
                raise can.CanOperationError(f"Failed to receive: {error.strerror}", error.errno) from error
            if not ready:
                return None
        try:
            msg = self._capture(self._socket, False)
        except can.CanOperationError as exc:
            if exc.error_code in _WOULD_BLOCK:
                return None
            raise
        if msg is not None and not msg.channel:
            msg.channel = self.bus.channel
        return msg
