"""The daemon's status and command socket: a Unix stream socket for its owner and group (0660:
the operators, so that `lashgate estop` needs no root).

A client writes one JSON line, {"cmd": "status" | "arm" | "park" | "estop" | "reset"}, and reads
one JSON line back: {"ok": true, ...} or {"ok": false, "error": "..."}. Everything is
non-blocking and polled from the real-time loop, so a slow or hostile client cannot stall it: a
client that has not sent its whole line within CLIENT_TIMEOUT is hung up on, so that clients
that connect and say nothing cannot take every place and lock an e-stop out. A cycle with
nothing to do costs the loop one poll(2) of the sockets, not an accept and a read that fail.
"""

from __future__ import annotations

import json
import os
import select
import socket
import stat
from pathlib import Path
from typing import Callable

MAX_REQUEST = 4096
MAX_CLIENTS = 8
CLIENT_TIMEOUT = 2.0  # s a client has to send its request line


class ControlSocketError(RuntimeError):
    pass


def _in_use(path: Path) -> bool:
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    try:
        probe.connect(str(path))
        return True
    except OSError:
        return False
    finally:
        probe.close()


class ControlServer:
    def __init__(self, path: str | Path, handler: Callable[[dict], dict]):
        self.path, self.handler = Path(path), handler
        self.requests = self.bad_requests = 0
        try:
            self.path.parent.mkdir(mode=0o700, parents=True, exist_ok=True)
            if self.path.exists() or self.path.is_symlink():
                if not stat.S_ISSOCK(self.path.lstat().st_mode):
                    raise ControlSocketError(f"{self.path} exists and is not a socket; not touching it")
                if _in_use(self.path):
                    raise ControlSocketError(f"another lashgate is running with {self.path}")
                self.path.unlink()
            self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
            old = os.umask(0o117)
            try:
                self.sock.bind(str(self.path))
            finally:
                os.umask(old)
            # the owner and its group (the operators: `lashgate estop` without root), nobody else
            os.chmod(self.path, 0o660)
            self.sock.listen(MAX_CLIENTS)
            self.sock.setblocking(False)
        except OSError as exc:
            raise ControlSocketError(f"cannot create the status socket {self.path}: {exc} "
                                     "(choose another with --status-socket)") from exc
        self._clients: list[tuple[socket.socket, bytearray, float]] = []  # (connection, what came, deadline)
        self._ready = select.poll()  # the listening socket and every client's
        self._ready.register(self.sock, select.POLLIN)

    def poll(self, t: float) -> None:
        """Take the connections and request bytes waiting at time t (s, any monotonic clock), answer
        every complete request, and hang up on clients past their deadline."""
        if self._ready.poll(0):
            while len(self._clients) < MAX_CLIENTS:
                try:
                    conn, _ = self.sock.accept()
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break
                conn.setblocking(False)
                self._ready.register(conn, select.POLLIN)
                self._clients.append((conn, bytearray(), t + CLIENT_TIMEOUT))
            self._clients = [client for client in self._clients if self._read(client)]
        if self._clients:
            self._clients = [client for client in self._clients if self._in_time(client, t)]

    def _read(self, client: tuple[socket.socket, bytearray, float]) -> bool:
        """Take what the client sent; answer its request once the line is whole. True while it is
        still to say it."""
        conn, buf, _ = client
        try:
            chunk = conn.recv(MAX_REQUEST)
        except (BlockingIOError, InterruptedError):
            return True
        except OSError:
            self._hang_up(conn)
            return False
        if not chunk:
            self._hang_up(conn)
            return False
        buf += chunk
        if b"\n" not in buf and len(buf) <= MAX_REQUEST:
            return True
        self._ready.unregister(conn)
        self._answer(conn, bytes(buf).split(b"\n", 1)[0])
        return False

    def _in_time(self, client: tuple[socket.socket, bytearray, float], t: float) -> bool:
        """False, after hanging up on it, for a client whose request line is overdue at t."""
        if t <= client[2]:
            return True
        self._hang_up(client[0])
        return False

    def _hang_up(self, conn: socket.socket) -> None:
        self._ready.unregister(conn)
        conn.close()

    def _answer(self, conn: socket.socket, line: bytes) -> None:
        self.requests += 1
        try:
            request = json.loads(line)
            if not isinstance(request, dict) or not isinstance(request.get("cmd"), str):
                raise ValueError('expected {"cmd": "..."}')
            reply = self.handler(request)
        except (ValueError, UnicodeDecodeError) as exc:
            self.bad_requests += 1
            reply = {"ok": False, "error": f"bad request: {exc}"}
        try:
            conn.sendall((json.dumps(reply, default=str) + "\n").encode())
        except OSError:
            pass
        finally:
            conn.close()

    def close(self) -> None:
        for conn, _, _ in self._clients:
            conn.close()
        self.sock.close()
        try:
            self.path.unlink()
        except OSError:
            pass


def request(path: str | Path, cmd: str, timeout: float = 2.0) -> dict:
    """One request to a running daemon (the client side)."""
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    sock.settimeout(timeout)
    try:
        sock.connect(str(path))
        sock.sendall((json.dumps({"cmd": cmd}) + "\n").encode())
        data = bytearray()
        while b"\n" not in data:
            chunk = sock.recv(65536)
            if not chunk:
                break
            data += chunk
    except OSError as exc:
        raise ControlSocketError(f"no lashgate daemon answers on {path}: {exc}") from exc
    finally:
        sock.close()
    try:
        return json.loads(bytes(data).split(b"\n", 1)[0])
    except ValueError as exc:
        raise ControlSocketError(f"the daemon on {path} sent a reply that is not JSON") from exc
