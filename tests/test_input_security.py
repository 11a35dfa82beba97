"""Who may move the cabin: the motion input's allow-list, its shared-key authentication, one
sender per stream, refusal of out-of-range targets, and the refusal to arm an exposed input.
Unit checks on the sans-I/O input, then the service in its own process with senders on two
loopback addresses (127.0.0.1 the motion PC, 127.0.0.2 an intruder on the LAN)."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gateway.config import load_config, load_preset
from gateway.motion.setpoint_input import SetpointInput
from gateway.motion.setpoints import encode_native

CFG = load_preset("motion-base-3dof")
KEY = b"0123456789abcdef0123456789abcdef"
PC, INTRUDER = ("127.0.0.1", 40000), ("127.0.0.2", 40001)


def test_only_allowed_senders_and_with_a_key_only_signed_datagrams_are_taken():
    inp = SetpointInput(CFG)
    assert inp.on_datagram(encode_native([0.01, 0.0, 0.0], 1), 0.0, PC)
    assert not inp.on_datagram(encode_native([0.05, 0.0, 0.0], 2), 0.01, INTRUDER)
    assert inp.dropped["not_allowed"] == 1 and inp.targets["front"] == pytest.approx(0.01)
    keyed = SetpointInput(CFG, KEY)
    assert not keyed.on_datagram(encode_native([0.01, 0.0, 0.0], 1), 0.0, PC)  # unsigned
    assert not keyed.on_datagram(encode_native([0.01, 0.0, 0.0], 2, b"another key of 32 bytes........."), 0.0, PC)
    assert not keyed.on_datagram(b"0.1,0,0", 0.0, PC)  # text carries no tag
    signed = bytearray(encode_native([0.01, 0.0, 0.0], 3, KEY))
    signed[12] ^= 1  # a changed target
    assert not keyed.on_datagram(bytes(signed), 0.0, PC)
    assert keyed.dropped["unauthenticated"] == 4
    assert keyed.on_datagram(encode_native([0.01, 0.0, 0.0], 4, KEY), 0.0, PC)


def test_one_sender_owns_a_running_stream_and_a_restart_is_a_new_stream_only_when_parked():
    inp = SetpointInput(CFG)
    assert inp.on_datagram(encode_native([0.0] * 3, 1000), 0.0, PC)
    assert inp.on_datagram(encode_native([0.0] * 3, 5), 0.01, PC)  # parked: a restart starts a new stream
    inp.locked = True  # the machine runs
    assert not inp.on_datagram(encode_native([0.0] * 3, 7), 0.03, ("127.0.0.9", 1))  # not allowed anyway
    inp.allow = frozenset({"127.0.0.1", "127.0.0.2"})
    assert not inp.on_datagram(encode_native([0.0] * 3, 10 ** 6), 0.04, INTRUDER)
    assert inp.dropped["other_source"] == 1 and "second sender" in inp.interruption
    inp.interruption = None
    assert inp.on_datagram(encode_native([0.0] * 3, 10 ** 6 + 1), 0.05, PC)  # a higher sequence from anyone
    assert not inp.on_datagram(encode_native([0.0] * 3, 2), 0.06, PC)  # a restart while running
    assert "restarted" in inp.interruption


def test_an_exposed_input_refuses_to_arm_with_the_reason(tmp_path):
    from gateway.machine import CommandRefused, MachineState
    from harness import Machine

    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof"\n[input]\nhost = "0.0.0.0"\nport = 47011\n')
    m = Machine(load_config(path), supervised=True)
    m.run(1.5)
    sup = m.supervised.supervisor
    assert sup.state == MachineState.PARKED
    with pytest.raises(CommandRefused, match="neither input.allow"):
        sup.arm(m.runner.t)


# ------------------------------------------------------------------ across processes
class Sender(threading.Thread):
    """Native datagrams at 60 Hz from one source address, as motion software sends them."""

    def __init__(self, source, port, value, key=None, start_seq=1):
        super().__init__(daemon=True)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((source, 0))
        self.port, self.value, self.key, self.seq = port, value, key, start_seq
        self.running = threading.Event()
        self.running.set()

    def run(self):
        while self.running.is_set():
            self.sock.sendto(encode_native([self.value, -self.value, 0.0], self.seq, self.key), ("127.0.0.1", self.port))
            self.seq += 1
            time.sleep(1 / 60)

    def stop(self):
        self.running.clear()
        self.join(1.0)
        self.sock.close()


def control(sock_path: Path, cmd: str) -> dict:
    deadline = time.monotonic() + 20
    while not sock_path.exists():
        if time.monotonic() > deadline:
            raise TimeoutError("no status socket")
        time.sleep(0.05)
    s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    s.settimeout(5.0)
    s.connect(str(sock_path))
    s.sendall(json.dumps({"cmd": cmd}).encode() + b"\n")
    data = b""
    while not data.endswith(b"\n"):
        data += s.recv(65536)
    s.close()
    return json.loads(data)


def service(tmp_path, port, extra=""):
    path = tmp_path / "m.toml"
    path.write_text(f'base = "motion-base-3dof"\n[bus]\nchannel = "sec{port}"\n[input]\nport = {port}\n'
                    f'status_socket = "{tmp_path / "s.sock"}"\n{extra}')
    return subprocess.Popen([sys.executable, "-m", "gateway", "run", "-c", str(path), "-d", "14", "--json"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def wait_for(sock, predicate, timeout=15.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        doc = control(sock, "status")
        if predicate(doc):
            return doc
        time.sleep(0.1)
    raise AssertionError(f"not reached: {doc}")


def armed_beside(tmp_path, port, extra, pc, other) -> dict:
    """The service in its own process, the motion PC and another sender streaming; armed; the
    status once the front axis follows the PC's 0.02 rad."""
    proc = service(tmp_path, port, extra)
    sock = tmp_path / "s.sock"
    try:
        pc.start()
        other.start()
        wait_for(sock, lambda d: d["state"] == "parked")
        assert control(sock, "arm")["ok"]
        return wait_for(sock, lambda d: abs(d["axes"]["front"]["reference"] - 0.02) < 0.002)
    finally:
        pc.stop()
        other.stop()
        out, err = proc.communicate(timeout=60)
        assert proc.returncode == 0, err


def test_an_intruder_on_the_lan_neither_moves_the_cabin_nor_locks_the_motion_pc_out(tmp_path):
    port = 47021
    # the intruder sends higher sequence numbers and a bigger motion
    doc = armed_beside(tmp_path, port, "", Sender("127.0.0.1", port, 0.02),
                       Sender("127.0.0.2", port, 0.1, start_seq=10 ** 6))
    assert doc["state"] == "running" and doc["input"]["dropped"].get("not_allowed", 0) > 10
    assert doc["axes"]["front"]["reference"] < 0.05  # the intruder's 0.1 rad never reached the cabin


def test_with_a_shared_key_an_unsigned_sender_is_refused_and_the_signed_one_drives(tmp_path):
    port = 47022
    key_file = tmp_path / "input.key"
    key_file.write_bytes(KEY)
    os.chmod(key_file, 0o600)
    doc = armed_beside(tmp_path, port, f'key_file = "{key_file}"\nhost = "0.0.0.0"\nallow = ["127.0.0.1", "127.0.0.2"]\n',
                       Sender("127.0.0.2", port, 0.02, key=KEY), Sender("127.0.0.1", port, 0.1, start_seq=10 ** 6))
    assert doc["state"] == "running" and doc["input"]["dropped"].get("unauthenticated", 0) > 10


def test_a_key_file_others_can_read_is_refused_in_one_line(tmp_path):
    key_file = tmp_path / "input.key"
    key_file.write_bytes(KEY)
    os.chmod(key_file, 0o644)
    proc = service(tmp_path, 47023, f'key_file = "{key_file}"\n')
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 1 and "chmod 600" in err and "Traceback" not in err, err


def test_a_built_in_cue_beyond_the_soft_limits_is_refused_by_the_config_check(tmp_path):
    from gateway.config import ConfigError

    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof"\n[axis.front.motion]\nsoft_min = -0.15\nsoft_max = 0.15\n')
    with pytest.raises(ConfigError, match=r"axis.front.cue.*-0.169"):
        load_config(path)
    for name in ("motion-base-3dof", "ensica-bench", "motion-base-3dof-cia402", "motion-base-3dof-odrive"):
        load_preset(name)  # every preset's cue fits its limits
