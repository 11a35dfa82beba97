"""Cross-process sessions: `lashgate emulate` and `lashgate run` (the service) as two processes on
a real bus, a motion sender on UDP, and `lashgate status/arm/park` as a third party.

    python tests/crossproc/driver.py SCENARIO WORKDIR --interface udp_multicast|socketcan [--netns]

Prints one JSON document with what it observed. With --netns it first sets up the private
network namespace it was started in (`unshare --net`): loopback up, multicast on, a route for
224.0.0.0/4, so udp_multicast never leaves the namespace. The tests (tests/test_crossproc.py)
judge the documents; this script only runs the processes and records.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from gateway.motion.setpoints import encode_native  # noqa: E402
from gateway.runners.control_socket import ControlSocketError, request  # noqa: E402
from gateway.runners.netns import prepare_loopback  # noqa: E402
from gateway.runners import kernel_sync as kernel_sync_runner  # noqa: E402

CHANNELS = {"udp_multicast": "239.74.163.2", "socketcan": "vcan0"}

_PROBE = """
import json
from pathlib import Path
from gateway.build_info import build_info, built_from, runs_compiled
info = build_info()
print(json.dumps({"compiled": runs_compiled(info),
                  "built_from_checkout": built_from(info, Path(%r))}))
""" % str(ROOT)


def lashgate_command() -> tuple[list[str], str]:
    """How the sessions start lashgate, and what that is: the installed build, as a user runs it,
    where it is a compiled build of exactly this checkout (`python -I`: the checkout is not on its
    path); else the checkout's sources."""
    probe = subprocess.run([sys.executable, "-I", "-c", _PROBE], capture_output=True, text=True, cwd="/")
    found = json.loads(probe.stdout.strip().splitlines()[-1]) if probe.returncode == 0 else {}
    if found.get("compiled") and found.get("built_from_checkout"):
        return [sys.executable, "-I", "-m", "gateway"], "the installed compiled build of this checkout"
    return [sys.executable, "-m", "gateway"], "this checkout's sources"


LASHGATE, LASHGATE_IS = lashgate_command()
UDP_PORT = 47310


def write_config(work: Path, interface: str, slow: bool, axes: int = 3, cycle_hz: float | None = None,
                 sync: str = "gateway", profile: str = "native", input_extra: str = "", realtime: str = "") -> Path:
    """The default machine on this transport, its drives on `profile`. axes > 3 adds copies of
    the front axis (nodes 4..); with more than 3 axes or a faster cycle than 500 Hz the load
    encoders are left out and the bus budget raised to 0.9, or the frames would not fit a
    1 Mbit/s bus (lashgate busload). `realtime`: the body of a [realtime] table (the real-time
    set-up, which `lashgate emulate` applies too)."""
    text = (ROOT / "config" / "motion-base-3dof.toml").read_text()
    if axes > 3 or (cycle_hz or 500.0) > 500.0:
        text = text.replace("load_counts_per_rev = 131072", "load_counts_per_rev = 0").replace(
            "load_limit = 0.7", "load_limit = 0.9")
    if cycle_hz:
        text = text.replace("cycle_hz = 500.0", f"cycle_hz = {cycle_hz!r}")
    for node in range(4, axes + 1):
        text += (f"\n[axis.extra_{node}]\nnode = {node}\n[[axis.extra_{node}.cue.sines]]\n"
                 f"amplitude = 0.08\nfrequency = {0.2 + 0.05 * node:.2f}\n")
    # margins a busy host gives: these tests check states, reasons and torque bounds across processes,
    # not how fast a stall is caught (lock-step tests pin the watchdogs' timing exactly); a 20 ms
    # feedback timeout made a first test after a fresh install fault on a scheduler hiccup
    text = text.replace("feedback_timeout = 0.02", "feedback_timeout = 0.1").replace(
        "command_timeout = 0.05", "command_timeout = 0.25")
    text = text.replace('interface = "virtual"', f'interface = "{interface}"')
    text = text.replace('channel = "lashgate"', f'channel = "{CHANNELS[interface]}"')
    if profile != "native":  # as the motion-base-3dof-cia402 preset does
        text = text.replace("[axis_defaults.drive]\n", f'[axis_defaults.drive]\nprofile = "{profile}"\n', 1)
    if sync != "gateway":  # who sends SYNC ([bus] sync)
        text = text.replace("load_limit = 0.7", f'load_limit = 0.7\nsync = "{sync}"', 1)
    if slow:  # the UML guest's one slow CPU: the emulator cannot integrate 20 kHz in real time
        text = text.replace("cycle_hz = 500.0", "cycle_hz = 200.0")
        text = re.sub(r"(?m)^physics_hz = .*$", "physics_hz = 2000.0", text, count=1)
        # there even 2 kHz falls behind (about 40 % of its ticks are late), so its plant takes the
        # commands in bursts and motor − load no longer follows the torque in time: the encoder
        # cross-check (tested in lock-step, tests/test_faults.py) would trip on the emulator's
        # timing, not on an encoder
        text = text.replace("max_position_error = 0.05", "max_position_error = 0.05\nmax_encoder_disagreement = 1.0")
        # and its answers come 3 to 12 ms after the SYNC when the host is busy: the default 20 rad/s
        # loop (kp = J·ω², kd = 2·0.8·ω·J, ki = kp / 0.25 s on J = 56.6 kg·m²) loses the two-mass
        # resonance past about 6 ms of loop delay; the lane's 10 rad/s loop (ki = kp / 0.5 s) keeps
        # it at 7.5 ms (+3.75 ms jitter) on every draw tried, and at 10 ms on most (lock-step:
        # test_the_slow_lanes_loop_holds_7_5_ms_of_loop_delay). A 5 rad/s loop holds 15 ms there, but
        # failed the lane's tracking bound in the guest; beyond, the lane's checks skip on the
        # gateway's own lag count (tests/test_crossproc.py)
        text = text.replace(DEFAULT_GAINS, loop_gains(*SLOW_LOOP))
    port = "" if 'source = "can"' in input_extra else f"port = {UDP_PORT}\n"  # SETPOINT frames: no UDP listener
    text += f'\n[input]\n{port}status_socket = "{work / "lashgate.sock"}"\ntimeout = 0.5\n' + input_extra
    if realtime:
        text += f"\n[realtime]\n{realtime}"
    path = work / "machine.toml"
    path.write_text(text)
    return path


DEFAULT_GAINS = "kp = 22640.0\nki = 90560.0\nkd = 1811.0"  # the default machine's loops: 20 rad/s, 0.25 s
SLOW_LOOP = (10.0, 0.5)  # the UML lane's: bandwidth rad/s, integral time s


def loop_gains(bandwidth: float, integral_time: float, inertia: float = 56.6) -> str:
    """The default machine's loop gains, as its file writes them, for a bandwidth ω and an
    integral time: kp = J·ω², ki = kp / integral time, kd = 2·0.8·ω·J."""
    kp = inertia * bandwidth ** 2
    return f"kp = {kp:.1f}\nki = {kp / integral_time:.1f}\nkd = {2 * 0.8 * bandwidth * inertia:.1f}"


class Sender(threading.Thread):
    """Motion software: native datagrams at 60 Hz, a slow sine on every axis, a bad one now and then."""

    def __init__(self, amplitude=0.04, hz=0.3, axes=3):
        super().__init__(daemon=True)
        self.amplitude, self.hz, self.axes = amplitude, hz, axes
        self.running = threading.Event()
        self.running.set()
        self.sent = self.bad = 0

    def run(self) -> None:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        t0, seq = time.monotonic(), 0
        while self.running.is_set():
            t = time.monotonic() - t0
            v = self.amplitude * math.sin(2 * math.pi * self.hz * t)
            s.sendto(encode_native(([v, -v, 0.5 * v] * 2)[:self.axes], seq), ("127.0.0.1", UDP_PORT))
            seq += 1
            self.sent += 1
            if seq % 97 == 0:
                s.sendto(b"\x00garbage", ("127.0.0.1", UDP_PORT))
                self.bad += 1
            time.sleep(1 / 60)

    def stop(self) -> None:
        self.running.clear()


class Session:
    def __init__(self, work: Path, interface: str, slow: bool, emulate_args=(), log=True, axes=3, cycle_hz=None,
                 sync="gateway", profile="native", input_extra="", realtime=""):
        self.work = work
        self.cfg = write_config(work, interface, slow, axes, cycle_hz, sync, profile, input_extra, realtime)
        self.sock = work / "lashgate.sock"
        self.log = work / "session.log" if log else None
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        py = LASHGATE
        self.emulator = subprocess.Popen(py + ["emulate", "--config", str(self.cfg), "--json", *emulate_args],
                                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        time.sleep(0.5)
        gw = py + ["run", "--config", str(self.cfg), "--json"]
        if self.log:
            gw += ["--log", str(self.log)]
        self.gateway = subprocess.Popen(gw, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
        self.timeline: list[tuple[float, str]] = []
        self.t0 = time.monotonic()

    def note(self, text: str) -> None:
        self.timeline.append((round(time.monotonic() - self.t0, 3), text))

    def status(self) -> dict | None:
        try:
            return request(self.sock, "status")
        except ControlSocketError:
            return None

    def command(self, cmd: str) -> dict:
        if self.gateway.poll() is not None:  # say why, not just that its socket is gone
            _, err = self.gateway.communicate()
            raise RuntimeError(f"the gateway exited {self.gateway.returncode} before `{cmd}`: {err[-3000:]}")
        reply = request(self.sock, cmd)
        self.note(f"{cmd}: {reply.get('ok')} {reply.get('state', '')} {reply.get('error', '')}")
        return reply

    def wait_state(self, states, timeout: float) -> dict | None:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            st = self.status()
            if st is not None and st["state"] in states:
                self.note(f"state {st['state']}")
                return st
            if self.gateway.poll() is not None:
                return None
            time.sleep(0.1)
        return None

    def stop_gateway(self, sig=signal.SIGTERM, timeout: float = 60.0) -> dict:
        self.gateway.send_signal(sig)
        out, err = self.gateway.communicate(timeout=timeout)
        self.note(f"gateway exited {self.gateway.returncode}")
        try:
            summary = json.loads(out) if out.strip() else None
        except ValueError:
            summary = None
        return {"returncode": self.gateway.returncode, "summary": summary, "stderr": err[-3000:]}

    def stop_emulator(self, timeout: float = 30.0) -> dict:
        if self.emulator.poll() is None:
            self.emulator.send_signal(signal.SIGTERM)
        out, err = self.emulator.communicate(timeout=timeout)
        try:
            summary = json.loads(out) if out.strip() else None
        except ValueError:
            summary = None
        return {"returncode": self.emulator.returncode, "summary": summary, "stderr": err[-2000:]}

    def kill_all(self) -> None:
        for p in (self.gateway, self.emulator):
            if p.poll() is None:
                p.kill()
                p.wait()


def decode_log(path: Path) -> dict:
    import can
    import cantools

    from gateway.protocol.recording import parse

    db = cantools.database.load_file(str(ROOT / "dbc" / "lashgate.dbc"))
    names, unknown, total, records = set(), 0, 0, 0
    for msg in can.LogReader(str(path)):
        total += 1
        if parse(msg) is not None:  # the gateway's own notes of its references (log only, not in the DBC)
            records += 1
            continue
        try:
            names.add(db.get_message_by_frame_id(msg.arbitration_id).name)
            db.decode_message(msg.arbitration_id, msg.data)
        except (KeyError, ValueError):
            unknown += 1
    return {"frames": total, "undecoded": unknown, "records": records, "messages": sorted(names)}


# ------------------------------------------------------------------ scenarios
def armed(s: Session, args) -> tuple[dict, Sender]:
    """Wait for the start's park, start the motion software, arm."""
    doc = {"parked": s.wait_state({"parked"}, args.timeout) is not None}
    sender = Sender()
    sender.start()
    time.sleep(1.0)
    doc["arm"] = s.command("arm")
    return doc, sender


def finish(s: Session, doc: dict, sender: Sender | None = None) -> dict:
    """Stop the motion software, then the service (SIGTERM), then the emulator; record their ends."""
    if sender is not None:
        sender.stop()
        doc["sender"] = {"sent": sender.sent, "bad": sender.bad}
    doc["gateway"] = s.stop_gateway()
    doc["emulator"] = s.stop_emulator()
    return doc


def full(s: Session, args) -> dict:
    """Start, park, arm with motion coming over UDP, park, SIGTERM."""
    doc, sender = armed(s, args)
    time.sleep(args.motion)
    running = s.status()
    doc["running"] = running
    doc["park"] = s.command("park")
    doc["parked_after_park"] = s.wait_state({"parked"}, args.timeout) is not None
    doc["rearm"] = s.command("arm")
    time.sleep(1.0)
    finish(s, doc, sender)  # SIGTERM while running: parks, then zero torque, then exits
    doc["log"] = decode_log(s.log) if s.log and s.log.exists() else None
    return doc


def kill9(s: Session, args) -> dict:
    """The gateway killed (-9) while holding the parked cabin: the drives' own watchdogs act."""
    doc = {"parked": s.wait_state({"parked"}, args.timeout) is not None}
    before = s.status()
    doc["torques_before"] = {n: a["torque"] for n, a in before["axes"].items()} if before else None
    s.gateway.kill()
    s.gateway.wait()
    s.note("gateway killed")
    time.sleep(1.0)
    doc["emulator"] = s.stop_emulator()
    return doc


def silent_drive(s: Session, args) -> dict:
    """The emulator stops (SIGSTOP: every drive silent at once) while the cabin moves."""
    doc, sender = armed(s, args)
    time.sleep(1.0)
    s.emulator.send_signal(signal.SIGSTOP)
    s.note("emulator stopped")
    doc["fault"] = s.wait_state({"fault"}, args.timeout)
    time.sleep(0.5)  # every axis' own feedback timeout has run out by now
    doc["after"] = s.status()
    s.emulator.send_signal(signal.SIGCONT)
    return finish(s, doc, sender)


def faulty_drive(s: Session, args) -> dict:
    """One drive latches a fault (EMCY) while the cabin moves; the others stop and hold."""
    doc, sender = armed(s, args)
    doc["fault"] = s.wait_state({"fault"}, args.timeout + args.fault_at)
    time.sleep(0.5)
    doc["after"] = s.status()
    return finish(s, doc, sender)


def input_loss(s: Session, args) -> dict:
    """The motion software stops sending while the cabin runs: the machine parks."""
    doc, sender = armed(s, args)
    time.sleep(2.0)
    sender.stop()
    s.note("sender stopped")
    doc["parking"] = s.wait_state({"parking", "parked"}, args.timeout)
    doc["parked_after_loss"] = s.wait_state({"parked"}, args.timeout)
    return finish(s, doc)


def link_down(s: Session, args) -> dict:
    """SocketCAN only: the interface goes down under the running gateway, then up again."""
    doc = {"parked": s.wait_state({"parked"}, args.timeout) is not None}
    subprocess.run(["ip", "link", "set", CHANNELS["socketcan"], "down"], check=True)
    s.note("vcan0 down")
    doc["fault"] = s.wait_state({"fault"}, args.timeout)
    subprocess.run(["ip", "link", "set", CHANNELS["socketcan"], "up"], check=True)
    s.note("vcan0 up")
    time.sleep(1.0)
    doc["after_up"] = s.status()
    doc["reset"] = s.command("reset")
    doc["parked_after_reset"] = s.wait_state({"parked"}, args.timeout) is not None
    return finish(s, doc)


class SyncListener(threading.Thread):
    """Records every SYNC on vcan0 with its kernel receive timestamp (epoch s) and counter."""

    def __init__(self):
        super().__init__(daemon=True)
        import can
        self.bus = can.Bus(interface="socketcan", channel=CHANNELS["socketcan"],
                           can_filters=[{"can_id": 0x080, "can_mask": 0x7FF}])
        self.syncs: list[tuple[float, int]] = []
        self.running = threading.Event()
        self.running.set()

    def run(self) -> None:
        while self.running.is_set():
            m = self.bus.recv(0.05)
            if m is not None and m.arbitration_id == 0x080 and m.data:
                self.syncs.append((m.timestamp, m.data[0]))

    def stop(self) -> list[tuple[float, int]]:
        self.running.clear()
        self.join(timeout=2.0)
        self.bus.shutdown()
        return self.syncs


KERNEL_SYNC_LOST = re.compile(re.escape(kernel_sync_runner.LOST) + r"([0-9.]+) s")


def kernel_sync(s: Session, args) -> dict:
    """SocketCAN only, [bus] sync = "kernel": the broadcast manager sends SYNC; park, follow UDP
    motion, then kill -9 the gateway: the kernel's SYNC ends with its socket. A gateway that
    stopped by itself is reported (gateway_failed), with the silence it judged the kernel by
    (kernel_sync_silence_s) where the kernel had been sending for a second (200 SYNCs) before."""
    listener = SyncListener()
    listener.start()
    try:
        doc, sender = armed(s, args)
        time.sleep(2.0)
        doc["running"] = s.status()
        sender.stop()
        if s.gateway.poll() is not None:
            raise RuntimeError(f"the gateway exited {s.gateway.returncode}: {s.gateway.communicate()[1][-3000:]}")
    except RuntimeError as exc:
        failed_at = time.time()
        time.sleep(1.0)
        syncs = listener.stop()
        out = {"killed_at": failed_at, "syncs": syncs, "gateway_failed": str(exc)[-1500:]}
        silence = KERNEL_SYNC_LOST.search(str(exc))
        if silence and len(syncs) >= 200:
            out["kernel_sync_silence_s"] = float(silence.group(1))
        out["emulator"] = s.stop_emulator()
        return out
    killed = time.time()
    s.gateway.kill()
    s.gateway.wait()
    s.note("gateway killed")
    time.sleep(1.0)
    syncs = listener.stop()
    doc["killed_at"] = killed
    doc["syncs"] = syncs
    doc["emulator"] = s.stop_emulator()
    return doc


ROGUE_TARGET = 0.23  # rad: what the rogue node asks of the front axis (within its soft limits, beyond the cue)


def signed_can_input(work: Path) -> str:
    """[input] lines for SETPOINT frames on the bus, signed with a key file written here."""
    key = work / "input.key"
    key.write_bytes(os.urandom(32))
    os.chmod(key, 0o600)
    return f'source = "can"\nkey_file = "{key}"\n'


class Rogue(threading.Thread):
    """A node on the bus sending the front axis ROGUE_TARGET every `period` s: unsigned frames and
    frames with made-up MACs, its counter running ahead."""

    def __init__(self, cfg_path: Path, period: float = 0.01):
        super().__init__(daemon=True)
        from gateway.config import load_config
        from gateway.fieldbus.codec import codec_for

        self.cfg = load_config(cfg_path)
        self.codec = codec_for(self.cfg)
        self.running = threading.Event()
        self.running.set()
        self.sent = 0
        self.period = period

    def run(self) -> None:
        import can

        from gateway.protocol import AxisSetpoint

        bus = can.Bus(interface=self.cfg.bus.interface, channel=self.cfg.bus.channel)
        node = self.cfg.axes["front"].node
        try:
            while self.running.is_set():
                mac = 0 if self.sent % 2 else int.from_bytes(os.urandom(3), "little")
                bus.send(self.codec.encode(AxisSetpoint(node, ROGUE_TARGET, (self.sent * 3) % 256, mac)))
                self.sent += 1
                time.sleep(self.period)
        finally:
            bus.shutdown()

    def stop(self) -> None:
        self.running.clear()
        if self.is_alive():
            self.join(5.0)


def can_setpoints(s: Session, args) -> dict:
    """input.source = can with a key: `lashgate send-motion` sends the cue as SETPOINT frames signed
    in the gateway's session, a rogue node sends the front axis elsewhere from the park on; arm,
    follow, SIGTERM. Records the front reference's peak while running, from the gateway's log."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    rate = 50.0 if args.slow else 100.0  # the UML guest's one slow CPU runs all four senders here
    sender = subprocess.Popen(LASHGATE + ["send-motion", "--config", str(s.cfg),
                               "--rate", f"{rate:g}"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    rogue = Rogue(s.cfg, 1.0 / rate)
    doc: dict = {}
    try:
        doc["parked"] = s.wait_state({"parked"}, args.timeout) is not None
        rogue.start()  # once the service is up: each of its frames reaches the input from then on
        time.sleep(1.0)
        doc["arm"] = s.command("arm")
        time.sleep(args.motion)
        doc["running"] = s.status()
        doc["rogue_sent_before_status"] = rogue.sent
        doc["status_text"] = human_status(doc["running"])
    finally:
        rogue.stop()
        sender.send_signal(signal.SIGTERM)
        _, err = sender.communicate(timeout=30)
        doc["sender"] = {"returncode": sender.returncode, "stderr": err[-1500:]}
    finish(s, doc)
    doc["front_reference_peak"] = _reference_peak(s.log, s.cfg) if s.log and s.log.exists() else None
    return doc


def human_status(status: dict | None) -> str:
    """What `lashgate status` prints for this status (rendered here: another process would cost the
    UML guest's one CPU the cycle)."""
    import contextlib
    import io

    from gateway.cli.operate import _print_status

    out = io.StringIO()
    if status is not None:
        with contextlib.redirect_stdout(out):
            _print_status(status)
    return out.getvalue()


def _reference_peak(log: Path, cfg_path: Path, settled: float = 1.5) -> float:
    """The front axis' largest |reference| while running, from `settled` s after arming on (the ramp
    that catches up with the stream after arming may overshoot it, within the soft limits)."""
    import can

    from gateway.config import load_config
    from gateway.protocol.recording import MachineRecord, ReferenceRecord, machine_state, parse

    node = load_config(cfg_path).axes["front"].node
    peak, state, armed = 0.0, None, None
    for msg in can.LogReader(str(log)):
        rec = parse(msg)
        if isinstance(rec, MachineRecord):
            state = machine_state(rec)
            armed = (armed or msg.timestamp) if state == "running" else None
        elif (isinstance(rec, ReferenceRecord) and rec.node == node and armed is not None
              and msg.timestamp - armed >= settled):
            peak = max(peak, abs(rec.position))
    return peak


SCENARIOS = {f.__name__: f for f in (full, kill9, silent_drive, faulty_drive, input_loss, link_down, kernel_sync,
                                     can_setpoints)}


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("scenario", choices=sorted(SCENARIOS))
    ap.add_argument("work", type=Path)
    ap.add_argument("--interface", choices=sorted(CHANNELS), required=True)
    ap.add_argument("--netns", action="store_true", help="set up the private namespace's loopback first")
    ap.add_argument("--slow", action="store_true", help="200 Hz cycle, 2 kHz physics (the UML guest)")
    ap.add_argument("--profile", choices=("native", "cia402"), default="native", help="the drives' profile")
    ap.add_argument("--timeout", type=float, default=20.0)
    ap.add_argument("--motion", type=float, default=3.0)
    ap.add_argument("--fault-at", type=float, default=4.0)
    args = ap.parse_args()
    if args.netns:
        prepare_loopback()
    args.work.mkdir(parents=True, exist_ok=True)
    emulate_args = ("--fault", f"rear_left@{args.fault_at}") if args.scenario == "faulty_drive" else ()
    s = Session(args.work, args.interface, args.slow, emulate_args,
                sync="kernel" if args.scenario == "kernel_sync" else "gateway", profile=args.profile,
                input_extra=signed_can_input(args.work) if args.scenario == "can_setpoints" else "")
    try:
        doc = SCENARIOS[args.scenario](s, args)
    finally:
        s.kill_all()
    doc["timeline"] = s.timeline
    doc["lashgate"] = LASHGATE_IS
    print(json.dumps(doc, default=str))
    return 0


if __name__ == "__main__":
    sys.exit(main())
