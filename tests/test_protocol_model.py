"""The protocol description: one declaration per signal gives the layout, the DBC, the limits and
the codec; hand-built protocols exercise what the native one does not (floats, other ID rules)."""

from __future__ import annotations

import math
import struct
from enum import IntEnum

import can
import cantools
import pytest

from gateway.protocol import NATIVE, Codec, DecodeError, DriveFeedback, EncodeError, NodeScaling, TorqueCommand
from gateway.protocol.dbc import render
from gateway.protocol.model import FIXED, FLAG, INTEGER, Conversion, Protocol, enum, signal, wire_message
from gateway.protocol.port import Port
from gateway.protocol.profiles import id_collisions

SCALING = NodeScaling(motor_counts_per_rev=4096, gear_ratio=10.0, rated_torque=100.0)

TORQUE_AT_MOTOR = Conversion("output N·m to motor N·m", "{v} * GEAR", "{x} / GEAR", lambda s: {"GEAR": s.gear_ratio})


class Mode(IntEnum):
    IDLE = 1
    CLOSED_LOOP = 8


@wire_message("STATUS", 0x01, 8, sender="DRIVE", comment="A test drive's status.")
class Status:
    node: int
    mode: Mode = signal("Mode", 0, 8, comment="axis state", conversion=enum(Mode))
    torque: float = signal("Torque", 32, 32, unit="N.m", is_float=True, conversion=TORQUE_AT_MOTOR,
                           comment="motor torque")
    ready: bool = signal("Ready", 8, 1, conversion=FLAG, comment="ready")


@wire_message("PING", 0x7FF, 2, sender="GATEWAY", comment="A gateway-level message.")
class Ping:
    level: float = signal("Level", 0, 16, signed=True, factor=0.5, unit="V", conversion=FIXED, comment="level")


SHIFTED = Protocol("shifted", (Status.WIRE, Ping.WIRE), nodes=range(0, 64), frame_id=lambda i, n: n << 5 | i)


def test_a_float_signal_and_an_other_id_rule_round_trip_and_agree_with_cantools():
    codec = Codec({3: SCALING}, SHIFTED)
    frame = codec.encode(Status(3, Mode.CLOSED_LOOP, 12.5, True))
    assert frame.arbitration_id == 3 << 5 | 1
    assert struct.unpack_from("<f", frame.data, 4)[0] == pytest.approx(1.25)  # at the motor
    back = codec.decode(frame)
    assert back == Status(3, Mode.CLOSED_LOOP, 12.5, True)
    db = cantools.database.load_string(render(SHIFTED), "dbc")
    ref = db.decode_message(frame.arbitration_id, frame.data, decode_choices=False)
    assert ref == {"Mode": 8, "Torque": pytest.approx(1.25), "Ready": 1}
    ping = codec.encode(Ping(-3.5))
    assert ping.arbitration_id == 0x7FF and codec.decode(ping) == Ping(-3.5)
    assert db.decode_message(0x7FF, ping.data) == {"Level": -3.5}


@pytest.mark.parametrize("torque", [math.nan, math.inf, 1e40, "12"])
def test_a_float_that_is_not_a_finite_single_is_an_encode_error(torque):
    with pytest.raises(EncodeError, match="Torque"):
        Codec({3: SCALING}, SHIFTED).encode(Status(3, Mode.IDLE, torque, False))


def test_a_reserved_enum_value_from_the_bus_is_a_decode_error_naming_the_message():
    codec = Codec({3: SCALING}, SHIFTED)
    with pytest.raises(DecodeError, match=r"STATUS_3: reserved Mode 2"):
        codec.decode(can.Message(arbitration_id=3 << 5 | 1, data=bytes([2]) + bytes(7), is_extended_id=False))


def test_the_port_counts_bad_frames_from_the_bus_but_lets_our_own_encode_bugs_raise():
    port = Port(Codec({1: SCALING}))
    assert port.receive(can.Message(arbitration_id=0x181, data=bytes(3), is_extended_id=False)) is None
    assert port.bad_frames == 1
    with pytest.raises(EncodeError):
        port.send([TorqueCommand(1, 1e9, True, False, 0)], 0.0)


def test_a_node_without_a_load_encoder_refuses_its_load_frames_both_ways():
    codec = Codec({1: SCALING})
    with pytest.raises(DecodeError, match="LOAD_FEEDBACK_1: node 1 has no load encoder"):
        codec.decode(can.Message(arbitration_id=0x281, data=bytes(5), is_extended_id=False))
    from gateway.protocol import LoadFeedback
    with pytest.raises(EncodeError, match="no load encoder"):
        codec.encode(LoadFeedback(1, 0.0, 0))


def test_signals_that_overlap_or_do_not_fit_are_refused_when_the_class_is_declared():
    with pytest.raises(TypeError, match="overlaps"):
        @wire_message("BAD", 1, 2, sender="DRIVE", comment="")
        class Bad:
            a: int = signal("A", 0, 8, comment="")
            b: int = signal("B", 4, 8, comment="")
    with pytest.raises(TypeError, match="outside 1 bytes"):
        @wire_message("BAD", 1, 1, sender="DRIVE", comment="")
        class Long:
            a: int = signal("A", 4, 8, comment="")
    with pytest.raises(TypeError, match="must be a signal"):
        @wire_message("BAD", 1, 1, sender="DRIVE", comment="")
        class Plain:
            a: int


def test_the_wire_limits_come_from_the_description():
    assert NATIVE.signal_range("COMMAND", "TargetTorque") == pytest.approx((-3276.8, 3276.7))
    assert NATIVE.signal_range("FEEDBACK", "MotorVelocity") == pytest.approx((-327.68, 327.67))
    assert [s.field for s in DriveFeedback.WIRE.signals] == ["position", "velocity", "state", "torque_saturated",
                                                            "watchdog_tripped", "alive"]


def test_profiles_whose_ids_collide_are_named_both():
    from gateway.protocol import profiles

    profiles.PROFILES["shifted"] = profiles.Profile("shifted", SHIFTED, "test", command="STATUS", feedback=(),
                                                    load_feedback=None)
    try:
        # native node 1's EMCY is 0x081; the shifted protocol's STATUS of node 4 is 4 << 5 | 1 = 0x081
        problems = id_collisions([("pitch", "native", 1), ("roll", "shifted", 4)])
        assert problems == ["frame ID 0x081 would be both EMCY_1 of axis 'pitch' (native) and "
                            "STATUS_4 of axis 'roll' (shifted)"]
        assert id_collisions([("pitch", "native", 1), ("roll", "shifted", 5)]) == []
        assert id_collisions([("a", "native", 1), ("b", "native", 2)]) == []
        # native and CiA 402 use the predefined connection set's IDs alike: nodes must differ
        assert "COMMAND_2 of axis 'b' (native) and RPDO1_2 of axis 'c' (cia402)" in " ".join(
            id_collisions([("b", "native", 2), ("c", "cia402", 2)]))
    finally:
        del profiles.PROFILES["shifted"]


def test_an_integer_signal_refuses_what_does_not_fit():
    @wire_message("T", 1, 1, sender="DRIVE", comment="")
    class T:
        node: int
        n: int = signal("N", 0, 8, comment="", conversion=INTEGER)

    codec = Codec({1: SCALING}, Protocol("t", (T.WIRE,), range(1, 2), lambda i, n: i + n))
    assert codec.decode(codec.encode(T(1, 255))) == T(1, 255)
    for bad in (256, -1, None):
        with pytest.raises(EncodeError, match='signal "N"'):
            codec.encode(T(1, bad))
