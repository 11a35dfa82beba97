"""The service's status socket and UDP motion input, on real sockets in this process: polled from
the loop, they answer what waits and cost nothing when nothing does, and clients that say nothing
cannot lock an e-stop out."""

from __future__ import annotations

import socket
import threading
import time

from gateway.config import load_preset
from gateway.motion.setpoint_input import SetpointInput
from gateway.motion.setpoints import encode_native
from gateway.runners.control_socket import CLIENT_TIMEOUT, MAX_CLIENTS, ControlServer, request
from gateway.runners.udp_input import UdpListener


def _poll_until(server: ControlServer, t: float, done, seconds: float = 5.0) -> None:
    end = time.monotonic() + seconds
    while not done() and time.monotonic() < end:
        server.poll(t)
        time.sleep(0.002)


def test_clients_that_say_nothing_are_hung_up_on_and_an_estop_still_gets_through(tmp_path):
    """Every place taken by a client that connects and sends nothing: an e-stop waits while
    their time runs, and is answered once they are hung up on, CLIENT_TIMEOUT after they came."""
    seen = []
    server = ControlServer(tmp_path / "lashgate.sock", lambda req: seen.append(req["cmd"]) or {"ok": True})
    silent = [socket.socket(socket.AF_UNIX, socket.SOCK_STREAM) for _ in range(MAX_CLIENTS)]
    try:
        for s in silent:
            s.connect(str(server.path))
        _poll_until(server, 0.0, lambda: len(server._clients) == MAX_CLIENTS)
        assert len(server._clients) == MAX_CLIENTS
        reply = {}
        estop = threading.Thread(target=lambda: reply.update(request(server.path, "estop", timeout=10.0)))
        estop.start()
        _poll_until(server, CLIENT_TIMEOUT * 0.9, lambda: bool(seen), seconds=0.5)
        assert seen == []  # every place is still taken, and in time
        _poll_until(server, CLIENT_TIMEOUT * 1.1, lambda: bool(seen))
        estop.join(10.0)
        assert seen == ["estop"] and reply == {"ok": True}
        for s in silent:  # hung up on: they read the end of the stream
            s.settimeout(2.0)
            assert s.recv(16) == b""
    finally:
        for s in silent:
            s.close()
        server.close()


def test_a_client_in_time_is_answered_and_one_that_hangs_up_is_let_go(tmp_path):
    server = ControlServer(tmp_path / "lashgate.sock", lambda req: {"ok": True, "state": "parked"})
    try:
        gone = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        gone.connect(str(server.path))
        _poll_until(server, 0.0, lambda: len(server._clients) == 1)
        gone.close()
        _poll_until(server, 0.1, lambda: not server._clients)
        assert server._clients == []
        reply = {}
        status = threading.Thread(target=lambda: reply.update(request(server.path, "status", timeout=10.0)))
        status.start()
        _poll_until(server, 0.2, lambda: bool(reply))
        status.join(10.0)
        assert reply == {"ok": True, "state": "parked"} and server.requests == 1
    finally:
        server.close()


def test_the_udp_input_takes_every_datagram_waiting_and_nothing_when_none_is():
    cfg = load_preset("motion-base-3dof")
    sink = SetpointInput(cfg)
    listener = UdpListener("127.0.0.1", 0)
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert listener.poll(sink, 0.0) == 0
        for seq in range(3):
            sender.sendto(encode_native([0.01, -0.01, 0.0], seq), listener.address)
        end = time.monotonic() + 5.0
        taken = 0
        while taken < 3 and time.monotonic() < end:
            taken += listener.poll(sink, 0.01)
            time.sleep(0.002)
        assert taken == 3 and sink.accepted == 3
        assert listener.poll(sink, 0.02) == 0
    finally:
        sender.close()
        listener.close()
