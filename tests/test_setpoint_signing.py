"""Signed SETPOINT frames (input.source = can with a shared key): only the motion software's
frames, fresh in the gateway's session, move the cabin. Lock-step, the gateway and the emulator
with the motion node as a third core on the same simulated bus."""

from __future__ import annotations

import dataclasses
import math

import cantools
import pytest

from gateway.config import load_preset
from gateway.machine import CommandRefused, MachineState
from gateway.motion.setpoint_mac import SetpointSigner, SetpointVerifier, setpoint_mac, session_key
from gateway.motion.setpoint_sender import SetpointSender
from gateway.protocol import AxisSetpoint, GatewayHeartbeat
from gateway.resources import dbc_path
from tests.harness import Machine

KEY = bytes(range(32))
BASE = load_preset("motion-base-3dof")
CFG = dataclasses.replace(BASE, input=dataclasses.replace(BASE.input, source="can"))
PERIOD = 0.01  # s between one axis' SETPOINT frames


def path(t: float) -> tuple[float, float, float]:
    v = 0.02 * math.sin(2 * math.pi * 0.5 * t)
    return v, -v, 0.0


def machine(key=KEY, draw=None):
    """The machine, and the motion software (SetpointSender of `path`, signed with KEY) as a third
    core on the bus; `m.sent_by(node)` lists the frames it sent."""
    m = Machine(CFG, supervised=True, key=key, draw_session=draw)
    node = SetpointSender(CFG, lambda t: list(path(t)), KEY)
    idx = m.runner.add(node, PERIOD, phase=0.003)
    m.sent_by_node = lambda: [f for _, sender, f in m.frames if sender == idx]
    return m, node


def running(m, judged_from: float):
    """Run to 1.5 s, arm, and run to 4 s; returns the worst front reference's distance from the
    motion software's path from `judged_from` on (a list filled as later runs go on)."""
    sup, front = m.supervised.supervisor, m.gateway.axes["front"]
    worst = [0.0, judged_from]

    def judge(idx, t):
        if idx == 0 and sup.state == MachineState.RUNNING and t >= worst[1]:
            worst[0] = max(worst[0], abs(front.reference.position - path(t)[0]))

    m.judge = judge
    m.run(1.5, judge)
    sup.arm(m.runner.t)
    m.run(4.0, judge)
    return worst


def test_signed_setpoint_frames_drive_the_machine_and_carry_the_mac_in_the_dbc():
    m, node = machine()
    worst = running(m, judged_from=2.5)
    sup, inp = m.supervised.supervisor, m.supervised.input
    assert sup.state == MachineState.RUNNING, sup.reason
    assert worst[0] < 0.005, worst
    assert inp.dropped_total == 0, inp.dropped
    assert node.signer.session == inp.session != 0
    db = cantools.database.load_file(str(dbc_path()))
    f = m.sent_by_node()[-1]
    decoded = db.decode_message(f.arbitration_id, bytes(f.data))
    assert db.get_message_by_frame_id(f.arbitration_id).name.startswith("SETPOINT_") and len(f.data) == 8
    assert decoded["SetpointMac"] != 0


def test_unsigned_forged_and_replayed_frames_are_refused_and_never_move_the_cabin():
    """While the machine runs on the signed stream, a rogue node sends (each for a second, 0.1 rad
    on the front axis, its count ahead of the motion software's): unsigned frames, frames signed
    with another key in the right session, and the motion software's own frames from earlier in
    the session. Every one is refused and counted; the machine keeps running on the real stream."""
    m, node = machine()
    worst = running(m, judged_from=2.5)
    sup, inp = m.supervised.supervisor, m.supervised.input
    codec, front = node.codec, m.gateway.axes["front"]
    forger = SetpointSigner(b"another key, 32 bytes long......")
    forger.on_heartbeat(GatewayHeartbeat(0, 0, inp.session))  # it hears the session too
    sent = m.sent_by_node()
    recorded = [f for f in sent if f.arbitration_id == sent[0].arbitration_id][:200]
    ahead = lambda: (node.signer._counts[front.node] + 5) % 256  # noqa: E731

    def unsigned(t):
        return codec.encode(AxisSetpoint(front.node, 0.1, ahead()))

    def forged(t):
        return codec.encode(forger.sign(front.node, 0.1))

    def replayed(t):
        return recorded[(int(t * 100) + 100) % len(recorded)]  # from half a period of the path away

    def refused():
        return inp.dropped["unauthenticated"] + inp.dropped["stale"]

    for attack in (unsigned, forged, replayed):
        before = refused()
        t0 = m.runner.t
        until = t0 + 1.0

        def send(idx, t, attack=attack):
            m.judge(idx, t)
            if idx == 0 and t < until:
                m.runner.send(5, [attack(t)], t)

        m.run(until, send)
        assert refused() - before >= 90, (attack.__name__, inp.dropped)
    m.run(m.runner.t + 0.5, m.judge)
    assert sup.state == MachineState.RUNNING, sup.events
    assert worst[0] < 0.005, worst  # the rogue's 0.1 rad never reached the reference
    assert inp.dropped["other_source"] == 0  # refused before they could look like a second sender


def test_frames_of_an_earlier_session_are_refused_and_cannot_be_armed_on():
    """A recording of a whole signed session, replayed to a gateway that started again (another
    session), is refused frame by frame; parked, the gateway draws new sessions, and arming is
    refused (the input is not live)."""
    first, node = machine(draw=lambda: 0x1234)
    running(first, judged_from=2.5)
    recording = first.sent_by_node()
    draws = iter(range(0x5000, 0x6000))
    m = Machine(CFG, supervised=True, key=KEY, draw_session=lambda: next(draws))
    inp, sup = m.supervised.input, m.supervised.supervisor
    assert inp.session != 0x1234
    state = {"i": 0}

    def replay(idx, t):
        if idx == 0:
            while state["i"] < len(recording) and state["i"] < t / PERIOD * 3:
                m.runner.send(2, [recording[state["i"]]], t)
                state["i"] += 1

    m.run(3.0, replay)
    assert inp.accepted == 0 and inp.dropped["unauthenticated"] > 100, inp.dropped
    assert inp.frame_signatures.sessions > 1  # parked: a refused frame drew a new session
    assert sup.state == MachineState.PARKED
    with pytest.raises(CommandRefused):
        sup.arm(m.runner.t)
    assert all(abs(a.reference.position - CFG.axes[n].motion.park_position) < 1e-9 for n, a in m.gateway.axes.items())


def test_a_sender_that_restarts_its_count_gets_a_new_session_while_parked():
    """The motion software restarts (its counts from 0 again, in the session it hears): refused,
    so the gateway, parked, draws a new session once the node's frames have all been refused for
    the hold. Arming is refused until the sender has frames in the new session; then it arms."""
    m, node = machine()
    m.run(1.5)
    inp, sup = m.supervised.input, m.supervised.supervisor
    assert inp.accepted > 0
    session, verifier = inp.session, inp.frame_signatures
    node.signer = SetpointSigner(KEY)  # started again: it knows no session until the next heartbeat
    restarted = m.runner.t
    while inp.session == session:
        m.run(m.runner.t + 0.001)
        assert m.runner.t - restarted < verifier.hold + 0.2, "no new session"
    assert m.runner.t - restarted >= verifier.hold - 0.02  # not at the first refused frame
    assert inp.dropped["unauthenticated"] > 0
    with pytest.raises(CommandRefused, match="live motion input"):  # the sender has not moved yet
        sup.arm(m.runner.t)
    m.run(m.runner.t + 1.5 / CFG.cycle_hz)  # the new session is announced at the next cycle, not the next heartbeat
    assert node.signer.session == inp.session
    m.run(m.runner.t + 0.1)
    sup.arm(m.runner.t)
    m.run(m.runner.t + 3.0)
    assert sup.state == MachineState.RUNNING, sup.reason
    front = m.gateway.axes["front"]
    assert abs(front.reference.position - path(m.runner.t)[0]) < 0.005


def test_a_sender_restarting_while_running_parks_the_machine_and_only_then_gets_a_new_session():
    """While running, refused frames never draw a new session (a rogue could otherwise make the
    stream lose its session): a sender that restarts mid-motion is refused, its silence parks
    the machine, and only then, parked, does the gateway draw a new session the sender follows."""
    m, node = machine()
    running(m, judged_from=2.5)
    inp, sup = m.supervised.input, m.supervised.supervisor
    session = inp.session
    node.signer = SetpointSigner(KEY)
    t0 = m.runner.t
    m.run(t0 + 0.4)  # within input.timeout: still running, still the same session
    assert sup.state == MachineState.RUNNING and inp.session == session
    m.run(t0 + 3.0)
    parking = [e for _, e in sup.events if e.startswith("parking")]
    assert parking and "silent" in parking[-1], sup.events
    assert sup.state == MachineState.PARKED and inp.session != session
    sup.arm(m.runner.t)
    m.run(m.runner.t + 2.0)
    assert sup.state == MachineState.RUNNING, sup.reason


def test_the_mac_covers_node_target_and_whole_count():
    sk = session_key(KEY, 7)
    mac = setpoint_mac(sk, 1, 0.012345, 300)
    assert mac == setpoint_mac(sk, 1, 0.012345 + 1e-8, 300)  # the same wire value (1 µrad steps)
    assert len({mac, setpoint_mac(sk, 2, 0.012345, 300), setpoint_mac(sk, 1, 0.012346, 300),
                setpoint_mac(sk, 1, 0.012345, 300 + 256), setpoint_mac(session_key(KEY, 8), 1, 0.012345, 300)}) == 5
    with pytest.raises(ValueError, match="outside"):
        setpoint_mac(sk, 1, 3000.0, 0)
    v = SetpointVerifier(KEY, hold=0.5, draw=lambda: 7)
    signer = SetpointSigner(KEY)
    signer.on_heartbeat(GatewayHeartbeat(0, 0, 7))
    frames = [signer.sign(1, 0.01 * i) for i in range(300)]  # past one wrap of the counter
    assert all(v.check(1, f.position, f.counter, f.mac, 0.0) is None for f in frames)
    assert v.check(1, frames[-1].position, frames[-1].counter, frames[-1].mac, 0.0)[0] == "stale"  # a repeat
    old = frames[44]  # the same counter as the next, one wrap earlier
    assert v.check(1, old.position, (frames[-1].counter + 1) % 256, old.mac, 0.0)[0] == "unauthenticated"


def test_a_rogue_flooding_refused_frames_neither_draws_sessions_nor_keeps_the_motion_software_out():
    """A rogue sending garbage for the front axis at 500 Hz while the motion software's frames are
    taken: no new session is drawn (the node's frames are being taken), the machine arms at the
    first try and runs on the stream with the flood going on."""
    m, node = machine()
    inp, sup = m.supervised.input, m.supervised.supervisor
    codec = node.codec
    worst, armed = [0.0], [math.inf]

    def rogue(idx, t):
        if idx == 0:
            m.runner.send(5, [codec.encode(AxisSetpoint(1, 0.1, int(t * 500) % 256, 0x654321))], t)
            if sup.state == MachineState.RUNNING and t >= armed[0] + 1.0:
                worst[0] = max(worst[0], abs(m.gateway.axes["front"].reference.position - path(t)[0]))

    m.run(1.0, rogue)
    drawn = inp.frame_signatures.sessions  # (one more at the start is fine: no frame was taken yet)
    assert inp.fresh(m.runner.t)
    m.run(3.0, rogue)
    assert inp.dropped["unauthenticated"] + inp.dropped["stale"] > 1000
    assert inp.frame_signatures.sessions == drawn <= 2, (drawn, inp.frame_signatures.sessions)
    sup.arm(m.runner.t)
    armed[0] = m.runner.t
    m.run(armed[0] + 3.0, rogue)
    assert sup.state == MachineState.RUNNING, sup.events
    assert worst[0] < 0.005, worst


def test_unsigned_frames_on_a_bus_not_declared_closed_refuse_arming_with_the_reason():
    """source = can with neither input.key_file nor input.trusted_bus: the frames are taken (the
    machine parks on a live stream) but arming is refused, saying why; trusted_bus arms."""
    for trusted in (False, True):
        cfg = dataclasses.replace(CFG, input=dataclasses.replace(CFG.input, trusted_bus=trusted))
        m = Machine(cfg, supervised=True)
        m.runner.add(SetpointSender(cfg, lambda t: list(path(t))), PERIOD, phase=0.003)  # unsigned
        m.run(1.5)
        sup = m.supervised.supervisor
        assert sup.state == MachineState.PARKED and m.supervised.input.fresh(m.runner.t)
        if trusted:
            sup.arm(m.runner.t)
            assert sup.state == MachineState.RUNNING
        else:
            with pytest.raises(CommandRefused, match="unsigned .* any node on the bus could move the cabin"):
                sup.arm(m.runner.t)


def test_random_setpoint_frames_never_move_the_cabin_nor_shift_the_stream_off_its_count():
    """Seeded random SETPOINT frames (any node, target within the soft limits, counter and MAC) at
    1 kHz beside the signed stream of a running machine: none is taken, the stream's every frame
    is, and the reference stays on the motion software's path."""
    import random

    m, node = machine()
    worst = running(m, judged_from=2.5)
    inp, sup = m.supervised.input, m.supervised.supervisor
    rng = random.Random(20261218)
    accepted = inp.accepted
    legit_before = len(m.sent_by_node())

    def noise(idx, t):
        m.judge(idx, t)
        if idx == 0:
            for _ in range(2):  # the gateway ticks at 500 Hz
                frame = node.codec.encode(AxisSetpoint(rng.choice((1, 2, 3)), rng.uniform(-0.24, 0.24),
                                                       rng.randrange(256), rng.randrange(1 << 24)))
                m.runner.send(5, [frame], t)

    m.run(7.0, noise)
    legit = len(m.sent_by_node()) - legit_before
    assert sup.state == MachineState.RUNNING, sup.events
    assert inp.dropped["unauthenticated"] + inp.dropped["stale"] >= 2990  # every one of 3 s at 1 kHz
    assert abs((inp.accepted - accepted) - legit) <= 3, (inp.accepted - accepted, legit)  # frames in flight
    assert worst[0] < 0.005, worst


def test_a_can_input_opens_no_udp_listener_and_says_so_for_a_port(tmp_path):
    """SETPOINT frames and datagrams never feed one stream: input.port with source = can is a
    configuration error, and so is run --input-port."""
    from click.testing import CliRunner

    from gateway.cli import main
    from gateway.config import ConfigError, load_config

    path = tmp_path / "m.toml"
    path.write_text('base = "motion-base-3dof"\n[input]\nsource = "can"\nport = 4321\n')
    with pytest.raises(ConfigError, match="input.port.*SETPOINT frames on the bus"):
        load_config(path)
    path.write_text('base = "motion-base-3dof"\n[input]\nsource = "can"\n')
    r = CliRunner().invoke(main, ["run", "-c", str(path), "--input-port", "4321", "-d", "1"])
    assert r.exit_code == 2 and "--input-port is the UDP input's" in r.output, r.output
