"""The Codec against cantools over the whole signal ranges, and the DBC against its generator."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import can
import cantools
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gateway.protocol import (
    Codec, DecodeError, DriveFeedback, EncodeError, DriveState, Emergency, GatewayHeartbeat, GatewayState, Heartbeat,
    LoadFeedback, NmtState, NodeScaling, Sync, TorqueCommand,
)
from gateway.resources import dbc_path

ROOT = Path(__file__).resolve().parents[1]
SCALING = NodeScaling(motor_counts_per_rev=4096, gear_ratio=204.0, rated_torque=514.0, load_counts_per_rev=131072)
NODES = {n: SCALING for n in range(1, 7)}
CODEC = Codec(NODES)
DB = cantools.database.load_file(str(dbc_path()))


def raw_values(message) -> st.SearchStrategy:
    """Every signal of a DBC message drawn over its full raw integer range."""
    fields = {}
    for s in message.signals:
        lo, hi = (-(1 << (s.length - 1)), (1 << (s.length - 1)) - 1) if s.is_signed else (0, (1 << s.length) - 1)
        if s.name in STRICT_ENUMS:  # states outside the table are refused (tested below)
            fields[s.name] = st.sampled_from([int(v) for v, label in s.choices.items() if str(label) != "Reserved"])
        else:
            fields[s.name] = st.integers(lo, hi)
    return st.fixed_dictionaries(fields)


STRICT_ENUMS = {"DriveState", "NmtState", "GatewayState"}


MESSAGES = [m for m in DB.messages if not m.is_extended_frame]  # the native protocol's (the records: below)


@pytest.mark.parametrize("message", MESSAGES, ids=[m.name for m in MESSAGES])
@settings(max_examples=150, deadline=None)
@given(data=st.data())
def test_every_frame_round_trips_bit_exact_and_agrees_with_cantools(message, data):
    raw = data.draw(raw_values(message))
    payload = message.encode(raw, scaling=False)
    frame = can.Message(arbitration_id=message.frame_id, data=payload, is_extended_id=False)
    msg = CODEC.decode(frame)
    assert msg is not None
    again = CODEC.encode(msg)
    assert bytes(again.data) == payload
    assert again.arbitration_id == message.frame_id
    assert again.dlc == message.length
    reference = message.decode(payload, decode_choices=False)
    if isinstance(msg, DriveFeedback):
        assert msg.position == pytest.approx(reference["MotorPosition"] * 2 * math.pi / (4096 * 204.0))
        assert msg.velocity == pytest.approx(reference["MotorVelocity"] / 204.0)
        assert int(msg.state) == reference["DriveState"]
    elif isinstance(msg, TorqueCommand):
        assert msg.torque == pytest.approx(reference["TargetTorque"] * 1e-3 * 514.0)
        assert msg.enable == bool(reference["Enable"])
    elif isinstance(msg, LoadFeedback):
        assert msg.position == pytest.approx(reference["LoadPosition"] * 2 * math.pi / 131072)


@settings(max_examples=300, deadline=None)
@given(torque=st.floats(-3.2767 * 514.0, 3.2767 * 514.0), enable=st.booleans(), alive=st.integers(0, 255))
def test_torque_survives_the_wire_within_its_quantum(torque, enable, alive):
    back = CODEC.decode(CODEC.encode(TorqueCommand(2, torque, enable, False, alive)))
    assert back.torque == pytest.approx(torque, abs=0.5e-4 * 514.0 + 1e-9)
    assert (back.enable, back.alive) == (enable, alive)


@settings(max_examples=300, deadline=None)
@given(position=st.floats(-2000.0, 2000.0), velocity=st.floats(-1.6, 1.6))
def test_feedback_survives_the_wire_within_its_quanta(position, velocity):
    fb = DriveFeedback(3, position, velocity, DriveState.ENABLED, False, True, 9)
    back = CODEC.decode(CODEC.encode(fb))
    assert back.position == pytest.approx(position, abs=SCALING.motor_rad_per_count)
    assert back.velocity == pytest.approx(velocity, abs=0.005 / 204.0 + 1e-12)
    assert back.watchdog_tripped and back.state == DriveState.ENABLED


def test_motor_position_wraps_like_a_32_bit_register():
    span = CODEC.position_span(1)
    a = CODEC.decode(CODEC.encode(DriveFeedback(1, span / 2 + 0.01, 0.0, DriveState.DISABLED, False, False, 0)))
    assert a.position == pytest.approx(-span / 2 + 0.01, abs=1e-5)


def test_other_messages_round_trip():
    for msg in (Sync(200), GatewayHeartbeat(NmtState.OPERATIONAL, GatewayState.FAULT),
                Heartbeat(4, NmtState.PRE_OPERATIONAL), Emergency(5, 0x8130, 1), LoadFeedback(6, 1.0, 7)):
        back = CODEC.decode(CODEC.encode(msg))
        if isinstance(msg, LoadFeedback):
            assert back.position == pytest.approx(1.0, abs=SCALING.load_rad_per_count)
        else:
            assert back == msg


@pytest.mark.parametrize("bad", [
    can.Message(arbitration_id=0x181, data=b"\x00" * 7, is_extended_id=False),  # short
    can.Message(arbitration_id=0x201, data=b"\x00" * 8, is_extended_id=False),  # long
    can.Message(arbitration_id=0x181, data=b"\x00" * 6 + b"\x03\x00", is_extended_id=False),  # reserved state
    can.Message(arbitration_id=0x181, is_remote_frame=True, dlc=8, is_extended_id=False),
    can.Message(arbitration_id=0x701, data=b"\x09", is_extended_id=False),  # unknown NMT state
    can.Message(arbitration_id=0x77F, data=b"\x05\x09", is_extended_id=False),  # unknown gateway state
])
def test_malformed_frames_are_refused_with_a_decode_error(bad):
    with pytest.raises(DecodeError):
        CODEC.decode(bad)


def test_frames_outside_the_protocol_or_for_unconfigured_nodes_are_not_ours():
    only_one = Codec({1: SCALING})
    assert only_one.decode(can.Message(arbitration_id=0x182, data=bytes(8), is_extended_id=False)) is None
    assert CODEC.decode(can.Message(arbitration_id=0x123, data=bytes(8), is_extended_id=False)) is None
    assert CODEC.decode(can.Message(arbitration_id=0x181, data=bytes(8), is_extended_id=True)) is None


def test_values_that_do_not_fit_are_refused_not_clipped():
    with pytest.raises(EncodeError, match="TargetTorque"):
        CODEC.encode(TorqueCommand(1, 2000.0, True, False, 0))  # > 3.2767 x rated
    with pytest.raises(EncodeError, match="node 9"):
        CODEC.encode(TorqueCommand(9, 1.0, True, False, 0))  # no such node


def test_every_signal_has_unit_range_and_comment():
    for m in DB.messages:
        assert m.comment, m.name
        for s in m.signals:
            assert s.comment, (m.name, s.name)
            assert s.minimum is not None and s.maximum is not None, (m.name, s.name)
            if s.scale != 1 or "Position" in s.name:
                assert s.unit, (m.name, s.name)


def test_checked_in_dbc_is_what_the_native_description_renders():
    from gateway.protocol import NATIVE
    from gateway.protocol.dbc import render
    from gateway.protocol.recording import RECORDING

    assert (ROOT / "dbc" / "lashgate.dbc").read_text(encoding="ascii") == render(NATIVE, RECORDING)


def test_checked_in_wire_functions_are_what_the_descriptions_generate():
    from gateway.protocol import codegen

    assert codegen.GENERATED_PATH.read_text(encoding="utf-8") == codegen.module_source(codegen.built_in_protocols())


def test_the_built_in_protocols_run_the_generated_functions_and_others_their_own_text():
    from gateway.protocol import NATIVE, codegen
    from gateway.protocol.codec import _factory
    from gateway.protocol.cia402.messages import CIA402

    for spec in (*NATIVE.messages, *CIA402.messages):
        if not spec.remote:
            assert _factory(codegen.DECODE, spec).__module__ == "gateway.protocol.wire_functions", spec.name
            assert _factory(codegen.ENCODE, spec).__module__ == "gateway.protocol.wire_functions", spec.name
    # a description edited without rewriting the generated file: its own text runs, never the stale one
    spec = NATIVE.message("FEEDBACK")
    velocity = spec.signal("MotorVelocity")
    edited = dataclasses.replace(spec, signals=tuple(
        dataclasses.replace(s, factor=0.001) if s is velocity else s for s in spec.signals))
    assert codegen.tag(edited) == codegen.tag(spec)
    assert _factory(codegen.DECODE, edited).__module__ != "gateway.protocol.wire_functions"
    protocol = dataclasses.replace(NATIVE, messages=(edited,))
    fb = DriveFeedback(1, 0.1234, 0.05, DriveState.ENABLED, False, False, 7)
    frame = Codec(NODES, protocol).encode(fb)
    assert frame.data != CODEC.encode(fb).data  # ten times the velocity's counts
    assert Codec(NODES, protocol).decode(frame).velocity == pytest.approx(0.05, abs=1e-3 / SCALING.gear_ratio)


def test_the_recording_s_records_decode_with_the_dbc_to_the_values_written():
    """A recording decodes whole with cantools: the records are in the DBC, as 29-bit messages."""
    from gateway.protocol.recording import machine_frame, parse, reference_frames

    db = cantools.database.load_file(str(ROOT / "dbc" / "lashgate.dbc"))
    ref, acc = reference_frames(3, 0.1234, -0.5, 2.25)
    assert ref.is_extended_id and acc.is_extended_id
    assert db.decode_message(ref.arbitration_id, ref.data) == pytest.approx({"Position": 0.1234, "Velocity": -0.5})
    assert db.decode_message(acc.arbitration_id, acc.data) == {"Acceleration": 2.25}
    m = machine_frame("running", {1, 3}, 77)
    assert db.decode_message(m.arbitration_id, m.data, decode_choices=False) == {
        "MachineState": 4, "EnabledNodes": 0b101, "Cycle": 77}
    assert parse(ref).position == pytest.approx(0.1234) and parse(m).enabled == 0b101
