"""systemd's notify protocol (sd_notify(3)), for a Type=notify unit with WatchdogSec=.

READY=1 when the gateway runs, WATCHDOG=1 at half the watchdog interval while the real-time
loop is alive, STATUS= lines, STOPPING=1 on the way out. Without NOTIFY_SOCKET it does nothing.
"""

from __future__ import annotations

import os
import socket


class Notifier:
    def __init__(self, environ=os.environ):
        address = environ.get("NOTIFY_SOCKET", "")
        self.sock = None
        if address:
            if address.startswith("@"):
                address = "\0" + address[1:]
            self.address = address
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            self.sock.setblocking(False)  # never stall the real-time loop on a full notify queue
        usec = environ.get("WATCHDOG_USEC", "")
        self.watchdog_interval = int(usec) / 2e6 if usec.isdigit() and int(usec) > 0 else None
        self._next_ping = 0.0
        self.sent = self.dropped = 0

    def send(self, text: str) -> None:
        if self.sock is None:
            return
        try:
            self.sock.sendto(text.encode(), self.address)
            self.sent += 1
        except OSError:
            self.dropped += 1  # queue full, or systemd gone: the unit's watchdog will say so

    def ready(self, status: str) -> None:
        self.send(f"READY=1\nSTATUS={status}")

    def tick(self, t: float, status) -> None:
        """Call every cycle; pings the watchdog (and refreshes STATUS) when due."""
        if self.sock is None or self.watchdog_interval is None or t < self._next_ping:
            return
        self._next_ping = t + self.watchdog_interval
        self.send(f"WATCHDOG=1\nSTATUS={status()}")

    def stopping(self) -> None:
        self.send("STOPPING=1")

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
