"""The machine supervisor and the motion input, in lock-step with the emulator."""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import given, settings, strategies as st

from gateway.axis import AxisState
from gateway.config import load_preset
from gateway.machine import CommandRefused, MachineState
from gateway.motion.setpoint_input import SetpointInput
from gateway.protocol import ErrorCode
from gateway.motion.setpoints import SetpointError, decode, encode_native
from tests.harness import Machine

CFG = load_preset("motion-base-3dof")
NAMES = list(CFG.axes)


class Sender:
    """Native datagrams at 60 Hz from a sine, as motion software would send them."""

    def __init__(self, machine, amplitude=0.05, hz=0.5, stop_at=math.inf, rate=60.0):
        self.m, self.amplitude, self.hz, self.stop_at, self.period = machine, amplitude, hz, stop_at, 1.0 / rate
        self.next, self.seq = 0.0, 0

    def __call__(self, idx, t):
        if idx == 0 and t >= self.next and t < self.stop_at:
            v = self.amplitude * math.sin(2 * math.pi * self.hz * t)
            self.m.supervised.input.on_datagram(encode_native([v, -v, 0.5 * v], self.seq), t)
            self.seq += 1
            self.next += self.period


def started(sender_kwargs=None):
    m = Machine(CFG, supervised=True)
    send = Sender(m, **(sender_kwargs or {}))
    m.run(1.5, send)
    return m, send


def test_start_parks_then_arm_follows_the_input_within_the_soft_limits():
    m, send = started()
    sup = m.supervised.supervisor
    assert sup.state == MachineState.PARKED, sup.reason
    assert all(a.state == AxisState.ENABLED for a in m.gateway.axes.values())
    sup.arm(m.runner.t)
    m.run(5.0, send)
    assert sup.state == MachineState.RUNNING
    front = m.gateway.axes["front"]
    target = m.supervised.input.targets["front"]
    assert abs(front.reference.position - target) < 0.01
    assert abs(front.load_position - front.reference.position) < 0.005


def test_arm_is_refused_unless_parked_with_a_live_input():
    m = Machine(CFG, supervised=True)
    m.run(1.5)
    sup = m.supervised.supervisor
    with pytest.raises(CommandRefused, match="live motion input"):
        sup.arm(m.runner.t)
    m2, _ = started()
    s2 = m2.supervised.supervisor
    s2.arm(m2.runner.t)
    with pytest.raises(CommandRefused, match="parked"):
        s2.arm(m2.runner.t)


def test_input_loss_parks_the_machine():
    m, send = started({"stop_at": 3.0})
    sup = m.supervised.supervisor
    sup.arm(m.runner.t)
    m.run(3.0 + CFG.input.timeout + 0.1, send)
    assert sup.state in (MachineState.PARKING, MachineState.PARKED)
    assert "silent" in " ".join(e for _, e in sup.events)
    m.run(9.0, send)
    assert sup.state == MachineState.PARKED
    for n, a in m.gateway.axes.items():
        assert abs(a.reference.position - CFG.axes[n].motion.park_position) < 1e-9
        assert abs(a.load_position - a.reference.position) < 0.005


def test_estop_is_zero_torque_with_enable_off_at_once_and_latched():
    m, send = started()
    sup = m.supervised.supervisor
    sup.arm(m.runner.t)
    m.run(3.0, send)
    sup.estop(m.runner.t)
    m.run(3.1, send)
    cmds = [msg for t, msg in m.decoded(since=3.01, sender=0) if type(msg).__name__ == "TorqueCommand"]
    assert cmds and all(c.torque == 0.0 and not c.enable for c in cmds)
    with pytest.raises(CommandRefused):
        sup.arm(m.runner.t)
    sup.reset(m.runner.t)
    m.run(8.0, send)
    assert sup.state == MachineState.PARKED


def test_an_axis_fault_stops_the_others_and_zeroes_the_faulted_one():
    m, send = started()
    sup = m.supervised.supervisor
    sup.arm(m.runner.t)
    m.run(3.0, send)
    m.runner.send(1, m.emulator.inject_fault("rear_left", ErrorCode.OVER_CURRENT, m.runner.t), m.runner.t)
    m.run(4.0, send)
    assert sup.state == MachineState.FAULT and "rear_left" in sup.reason
    axes = m.gateway.axes
    assert axes["rear_left"].state == AxisState.FAULT and axes["rear_left"].torque == 0.0
    for n in ("front", "rear_right"):
        ramp = sup.ramps[n]
        assert ramp.at_rest and axes[n].state == AxisState.ENABLED  # quick stop, holding
    held = {n: sup.ramps[n].position for n in ("front", "rear_right")}
    m.run(5.0, send)
    assert {n: sup.ramps[n].position for n in held} == held


def test_native_datagrams_decode_and_bad_ones_are_counted():
    inp = SetpointInput(CFG)
    assert inp.on_datagram(encode_native([0.01, 0.02, 0.03], 1), 0.0)
    assert inp.targets == pytest.approx({"front": 0.01, "rear_left": 0.02, "rear_right": 0.03}, abs=1e-7)
    assert not inp.on_datagram(encode_native([0.01, 0.02, 0.03], 1), 0.01)  # same sequence: stale
    assert not inp.on_datagram(encode_native([0.01, 0.02], 2), 0.02)
    assert not inp.on_datagram(encode_native([float("nan"), 0.0, 0.0], 3), 0.03)
    assert not inp.on_datagram(b"LGSP\x02" + bytes(20), 0.04)
    assert not inp.on_datagram(b"\xff" * 3, 0.05)
    assert inp.dropped == {"stale": 1, "wrong_axis_count": 1, "not_finite": 1, "unsupported_version": 1,
                           "malformed": 1}
    before = dict(inp.targets)
    assert not inp.on_datagram(encode_native([9.0, -9.0, 0.0], 4), 0.06)  # far outside: refused, never clipped
    assert not inp.on_datagram(encode_native([1e30, 0.0, 0.0], 5), 0.07)
    assert inp.dropped["out_of_range"] == 2 and inp.targets == before and "soft limits" in inp.last_refused


def test_text_datagrams_as_flypt_and_simtools_send_them():
    assert decode(b"0.5,-0.25,0\r\n", 3).targets == (0.5, -0.25, 0.0)
    assert decode(b"A1=1;A2=-1;A3=0.1", 3).targets == (1.0, -1.0, 0.1)
    inp = SetpointInput(CFG)
    assert inp.on_datagram(b"1 -1 0\n", 0.0)
    m = CFG.axes["front"].motion
    assert inp.targets["front"] == pytest.approx(m.soft_max) and inp.targets["rear_right"] == pytest.approx(
        (m.soft_min + m.soft_max) / 2)
    for bad in (b"1,2,3", b"0.1,0.2", b"x,y,z", b"\xff\xfe", b"nan,0,0"):
        with pytest.raises(SetpointError):
            decode(bad, 3)


@settings(max_examples=3000, deadline=None)
@given(st.binary(max_size=64))
def test_any_datagram_is_taken_within_limits_or_counted(data):
    inp = SetpointInput(CFG)
    taken = inp.on_datagram(data, 0.0, ("127.0.0.1", 5000))
    assert taken == (inp.accepted == 1) and taken != (inp.dropped_total == 1)
    if taken:
        for n, v in inp.targets.items():
            m = CFG.axes[n].motion
            assert m.soft_min <= v <= m.soft_max


@settings(max_examples=500, deadline=None)
@given(st.lists(st.floats(allow_nan=True, allow_infinity=True, width=32), min_size=0, max_size=8),
       st.integers(0, 2 ** 32 - 1))
def test_any_native_datagram_is_taken_within_limits_or_counted(values, seq):
    data = struct.pack("<4sBBHI", b"LGSP", 1, len(values), 0, seq) + struct.pack(f"<{len(values)}f", *values)
    inp = SetpointInput(CFG)
    if inp.on_datagram(data, 0.0):
        assert len(values) == 3 and all(math.isfinite(v) for v in values)
        assert all(CFG.axes[n].motion.soft_min <= v <= CFG.axes[n].motion.soft_max for n, v in inp.targets.items())
    else:
        assert inp.dropped_total == 1


@pytest.mark.parametrize("encoder", ["motor_encoder", "load_encoder"])
def test_a_jumping_encoder_faults_its_axis_at_zero_torque(encoder):
    m, send = started()
    sup = m.supervised.supervisor
    sup.arm(m.runner.t)
    m.run(2.5, send)
    getattr(m.emulator.by_name["rear_right"], encoder).offset += 0.03  # a slipped encoder: 30 mrad at once
    m.run(2.6, send)
    a = m.gateway.axes["rear_right"]
    assert a.state == AxisState.FAULT and "encoder jumped" in a.fault_reason and a.torque == 0.0
    assert sup.state == MachineState.FAULT
    assert all(x.state == AxisState.ENABLED for n, x in m.gateway.axes.items() if n != "rear_right")


def test_setpoint_frames_on_can_drive_the_machine_like_datagrams():
    """input.source = can: SETPOINT frames from the motion software (checked against the DBC)."""
    import cantools
    import dataclasses

    from gateway.protocol import AxisSetpoint
    from gateway.resources import dbc_path

    cfg = dataclasses.replace(CFG, input=dataclasses.replace(CFG.input, source="can", trusted_bus=True))
    m = Machine(cfg, supervised=True)
    db = cantools.database.load_file(str(dbc_path()))
    codec = m.gateway.codec
    state = {"next": 0.0, "n": 0}

    def send(idx, t):
        if idx == 0 and t >= state["next"]:
            v = 0.04 * math.sin(2 * math.pi * 0.5 * t)
            frames = [codec.encode(AxisSetpoint(a.node, p, state["n"] % 256))
                      for a, p in zip(cfg.axes.values(), (v, -v, 0.0))]
            for f in frames:  # what goes on the wire is the DBC's SETPOINT_n
                assert db.get_message_by_frame_id(f.arbitration_id).name.startswith("SETPOINT_")
            m.runner.send(1, frames, t)
            state["n"] += 1
            state["next"] += 0.01

    m.run(1.5, send)
    sup = m.supervised.supervisor
    assert sup.state == MachineState.PARKED
    sup.arm(m.runner.t)
    m.run(4.0, send)
    assert sup.state == MachineState.RUNNING
    front = m.gateway.axes["front"]
    assert abs(front.reference.position - m.supervised.input.targets["front"]) < 0.01
    assert abs(front.load_position - front.reference.position) < 0.005
    stale = m.supervised.input.dropped["stale"]
    m.runner.send(1, [codec.encode(AxisSetpoint(1, 0.1, (state["n"] - 1) % 256))], m.runner.t)  # a repeat
    m.run(4.01)
    assert m.supervised.input.dropped["stale"] == stale + 1


def test_a_second_sender_of_setpoint_frames_parks_the_machine_and_is_refused_until_it_stops():
    """input.source = can: the bus names no sender. Another node sending SETPOINT frames for the
    front axis (0.1 rad, its count ahead of the motion software's) while the machine runs parks
    it, with the reason, before its targets move the cabin; parked, arming is refused while both
    send; once it stops, the motion software's count alone becomes the stream again."""
    import dataclasses

    from gateway.protocol import AxisSetpoint

    cfg = dataclasses.replace(CFG, input=dataclasses.replace(CFG.input, source="can", trusted_bus=True))
    m = Machine(cfg, supervised=True)
    codec = m.gateway.codec
    sup, inp = m.supervised.supervisor, m.supervised.input
    front = m.gateway.axes["front"]
    pc = {"next": 0.0, "n": 0}
    rogue = {"on": False, "next": 0.0}
    worst = [0.0]

    def legit(t):
        return 0.02 * math.sin(2 * math.pi * 0.5 * t)

    def send(idx, t):
        if idx != 0:
            return
        if t >= pc["next"]:
            v = legit(t)
            m.runner.send(1, [codec.encode(AxisSetpoint(a.node, p, pc["n"] % 256))
                              for a, p in zip(cfg.axes.values(), (v, -v, 0.0))], t)
            pc["n"] += 1
            pc["next"] += 0.01
        if rogue["on"] and t >= rogue["next"]:
            m.runner.send(1, [codec.encode(AxisSetpoint(front.node, 0.1, (pc["n"] + 5) % 256))], t)
            rogue["next"] = t + 0.01
        if sup.state == MachineState.RUNNING and t >= pc["judged_from"]:
            worst[0] = max(worst[0], abs(front.reference.position - legit(t)))

    pc["judged_from"] = 2.5  # the reference has come from the park position onto the stream
    m.run(1.5, send)
    sup.arm(m.runner.t)
    m.run(3.0, send)
    assert sup.state == MachineState.RUNNING and worst[0] < 0.005, worst
    rogue.update(on=True, next=m.runner.t)
    m.run(3.5, send)
    assert sup.state in (MachineState.PARKING, MachineState.PARKED), sup.reason
    parking = [e for _, e in sup.events if e.startswith("parking")][-1]
    assert "two senders" in parking and "front" in parking, sup.events
    assert worst[0] < 0.01, worst  # the rogue's 0.1 rad never reached the reference
    assert inp.dropped["other_source"] > 0
    m.run(6.0, send)
    assert sup.state == MachineState.PARKED
    with pytest.raises(CommandRefused, match="two senders"):
        sup.arm(m.runner.t)
    rogue["on"] = False
    m.run(6.0 + 2 * cfg.input.timeout, send)
    sup.arm(m.runner.t)
    pc["judged_from"], worst[0] = m.runner.t + 1.0, 0.0
    m.run(m.runner.t + 2.5, send)
    assert sup.state == MachineState.RUNNING and worst[0] < 0.005


def test_a_stalled_host_does_not_make_the_references_leap():
    m, send = started()
    sup = m.supervised.supervisor
    sup.arm(m.runner.t)
    m.run(2.0, send)
    before = {n: r.position for n, r in sup.ramps.items()}
    m.supervised.input.on_datagram(encode_native([0.15, -0.15, 0.15], 10 ** 6), m.runner.t)
    sup.on_tick(m.runner.t + 1.0)  # the next tick comes a whole second late
    period = 1.0 / CFG.cycle_hz
    for n, r in sup.ramps.items():
        assert abs(r.position - before[n]) <= CFG.axes[n].motion.max_velocity * 2 * period + 1e-12


def service_flow(cfg, *, followed, stopped, running_again, tolerance=0.005):
    """The service's flow on a machine in lock-step: parks, arms, follows the motion input (the
    followed(axis) position within `tolerance` of the reference), e-stops (stopped(emulator) true
    at once), resets and parks again (running_again(emulator) true). Each a profile's own check."""
    from gateway.machine import MachineState
    from harness import Machine

    m = Machine(cfg, supervised=True)
    send = Sender(m)
    m.run(1.5, send)
    sup = m.supervised.supervisor
    assert sup.state == MachineState.PARKED, sup.reason
    sup.arm(m.runner.t)
    m.run(5.0, send)
    front = m.gateway.axes["front"]
    assert sup.state == MachineState.RUNNING
    assert abs(front.reference.position - m.supervised.input.targets["front"]) < 0.01
    assert abs(followed(front) - front.reference.position) < tolerance
    sup.estop(m.runner.t)
    m.run(5.1, send)
    assert stopped(m.emulator)
    sup.reset(m.runner.t)
    m.run(8.0, send)
    assert sup.state == MachineState.PARKED, sup.reason
    assert running_again(m.emulator)



def test_arming_while_the_stream_turns_near_a_soft_limit_never_takes_the_reference_past_it():
    """Armed while the stream runs toward a soft limit and turns just inside it: the ramp that
    catches up with the stream brakes so as to stop on the limit, never past it (it overshot by
    its braking distance, to 10 mrad beyond the limit of a busy run's rear axis)."""
    m, send = started({"amplitude": 0.235, "hz": 0.5})
    sup = m.supervised.supervisor
    m.run(2.0, send)  # the stream heads from 0 toward -0.235 (the front axis) and +0.235 (rear left)
    sup.arm(m.runner.t)
    worst = {n: 0.0 for n in NAMES}

    def watch(idx, t):
        send(idx, t)
        if idx == 0:
            for n in NAMES:
                lim = CFG.axes[n].motion
                r = m.gateway.axes[n].reference.position
                worst[n] = max(worst[n], r - lim.soft_max, lim.soft_min - r)

    m.run(6.0, watch)
    assert sup.state == MachineState.RUNNING, sup.reason
    assert all(w <= 1e-9 for w in worst.values()), worst
