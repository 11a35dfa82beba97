"""The daemon's status and command socket: a Unix stream socket, owner-only (0600).

A client writes one JSON line, {"cmd": "status" | "arm" | "park" | "estop" | "reset"}, and reads
one JSON line back: {"ok": true, ...} or {"ok": false, "error": "..."}. Everything is
non-blocking and polled from the real-time loop, so a slow or hostile client cannot stall it.
"""

from __future__ import annotations

import json
import os
import socket
import stat
from pathlib import Path
from typing import Callable

MAX_REQUEST = 4096
MAX_CLIENTS = 8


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
        self._clients: list[tuple[socket.socket, bytearray]] = []

    def poll(self) -> None:
        while len(self._clients) < MAX_CLIENTS:
            try:
                conn, _ = self.sock.accept()
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            conn.setblocking(False)
            self._clients.append((conn, bytearray()))
        keep = []
        for conn, buf in self._clients:
            try:
                chunk = conn.recv(MAX_REQUEST)
            except (BlockingIOError, InterruptedError):
                keep.append((conn, buf))
                continue
            except OSError:
                conn.close()
                continue
            if not chunk:
                conn.close()
                continue
            buf += chunk
            if b"\n" not in buf and len(buf) <= MAX_REQUEST:
                keep.append((conn, buf))
                continue
            self._answer(conn, bytes(buf).split(b"\n", 1)[0])
        self._clients = keep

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
        for conn, _ in self._clients:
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
