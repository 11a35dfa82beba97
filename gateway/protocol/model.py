"""The description of a CAN protocol: messages, their signals, and how a signal becomes a field.

A protocol is described once, on its message classes: each field of a message dataclass that
travels on the wire is declared with `signal(...)`, giving its bit layout, its wire unit and the
conversion between the integer on the wire and the field's SI value. From that one description
come the DBC (gateway.protocol.dbc), the codec's compiled pack and unpack functions
(gateway.protocol.codec), the wire limits (`Protocol.signal_range`) and the bus-load figures.
Adding a signal is one line in its message class.

This module knows no project configuration: a node's physical scaling (encoder resolution, gear
ratio, rated torque) is a `NodeScaling` handed to the codec.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from enum import IntEnum
from functools import cached_property
from typing import Any, Callable, Iterable, dataclass_transform

_TWO_PI = 2.0 * math.pi


class ProtocolError(ValueError):
    """A frame or a message that does not fit the protocol."""


class EncodeError(ProtocolError):
    """A message this program made does not fit the wire (a value out of range, an unknown node):
    a bug or a bad configuration here, never something the bus did."""


class DecodeError(ProtocolError):
    """A frame from the bus with a protocol ID that does not fit its message (length, flags, a
    reserved value): something on the bus is wrong, the frame is dropped and counted."""


@dataclass(frozen=True)
class NodeScaling:
    """Physical scaling of one drive node. Torques and positions refer to the gearbox output."""

    motor_counts_per_rev: int  # encoder counts per motor revolution
    gear_ratio: float  # motor revolutions per output revolution
    rated_torque: float  # N·m at the output; a per-mille torque is of it
    load_counts_per_rev: int = 0  # load encoder counts per output revolution (0: none)

    @cached_property
    def motor_rad_per_count(self) -> float:
        return _TWO_PI / (self.motor_counts_per_rev * self.gear_ratio)

    @cached_property
    def load_rad_per_count(self) -> float:
        return _TWO_PI / self.load_counts_per_rev if self.load_counts_per_rev else 0.0


# ---------------------------------------------------------------------------------- conversions
@dataclass(frozen=True)
class Conversion:
    """How a field's SI value and a signal's integer on the wire map to each other.

    `decode` and `encode` are Python expression templates the codec compiles into one function
    per message and node: in `decode`, `{v}` is the raw integer (or float); in `encode`, `{x}` is
    the field value and the result is the raw integer (or float). `{f}` is the signal's factor,
    and the names in `constants(scaling)` are bound per node. `wraps`: the raw integer is taken
    modulo the signal's width (a wrapping counter register) instead of being range checked.
    `needs`: a reason this node cannot carry the signal, or None.
    """

    name: str
    decode: str
    encode: str
    constants: Callable[[NodeScaling | None], dict] = lambda s: {}
    wraps: bool = False
    needs: Callable[[NodeScaling | None], str | None] = lambda s: None
    enum: type[IntEnum] | None = None


INTEGER = Conversion("integer", "{v}", "round({x})")
FIXED = Conversion("fixed point", "{v} * {f}", "round({x} / {f})")  # the wire's unit is the field's
FLAG = Conversion("flag", "{v} == 1", "int({x})")
REAL = Conversion("a float in the field's unit", "{v}", "float({x})")  # for float32 signals, unscaled


def enum(cls: type[IntEnum]) -> Conversion:
    """An IntEnum field; a raw value outside the enum is a DecodeError."""
    return Conversion(f"enum {cls.__name__}", "{table}[{v}]", "int({x})", enum=cls)


MOTOR_ANGLE = Conversion(
    "motor encoder counts to output rad", "{v} * MOTOR_RAD", "round({x} / MOTOR_RAD)",
    lambda s: {"MOTOR_RAD": s.motor_rad_per_count}, wraps=True)
LOAD_ANGLE = Conversion(
    "load encoder counts to output rad", "{v} * LOAD_RAD", "round({x} / LOAD_RAD)",
    lambda s: {"LOAD_RAD": s.load_rad_per_count}, wraps=True,
    needs=lambda s: None if s.load_counts_per_rev else "has no load encoder configured")
LOAD_ANGLE_IF_ANY = Conversion(  # a load encoder's field in a frame that carries more (0 on a node without one)
    "load encoder counts to output rad, 0 without a load encoder", "{v} * LOAD_RAD",
    "(round({x} / LOAD_RAD) if LOAD_RAD else 0)", lambda s: {"LOAD_RAD": s.load_rad_per_count}, wraps=True)
MOTOR_SPEED = Conversion(
    "motor rad/s to output rad/s", "{v} * {f} / GEAR", "round({x} * GEAR / {f})",
    lambda s: {"GEAR": s.gear_ratio})
TORQUE_PERMILLE = Conversion(
    "per mille of the rated torque to output N·m", "{v} * {f} * 0.001 * RATED", "round({x} / RATED * 1000.0 / {f})",
    lambda s: {"RATED": s.rated_torque})


# -------------------------------------------------------------------------------- descriptions
@dataclass(frozen=True)
class Signal:
    """One signal of a message: its bits, its wire unit and factor, and its field."""

    name: str
    start: int
    length: int
    signed: bool = False
    factor: float = 1
    unit: str = ""
    comment: str = ""
    choices: tuple[tuple[int, str], ...] = ()
    conversion: Conversion = INTEGER
    is_float: bool = False  # an IEEE 754 single (length 32, byte aligned)
    field: str = ""  # the message field it fills, set by wire_message

    @property
    def raw_range(self) -> tuple[int, int]:
        if self.signed:
            return -(1 << (self.length - 1)), (1 << (self.length - 1)) - 1
        return 0, (1 << self.length) - 1

    def bounds(self) -> tuple[float, float]:
        """(minimum, maximum) in the signal's wire unit."""
        if self.is_float:
            return -3.4028234663852886e38, 3.4028234663852886e38
        lo, hi = self.raw_range
        return lo * self.factor, hi * self.factor


def signal(name: str, start: int, length: int, *, signed: bool = False, factor: float = 1, unit: str = "",
           comment: str, choices: Iterable[tuple[int, str]] = (), conversion: Conversion = INTEGER,
           is_float: bool = False, default: Any = dataclasses.MISSING) -> Any:
    """Declare a message field that travels on the wire as this signal (`default`: its value where
    a sender does not give one; only for trailing fields)."""
    return dataclasses.field(default=default, metadata={"signal": Signal(name, start, length, signed, factor, unit,
                                                                         comment, tuple(choices), conversion, is_float)})


@dataclass(frozen=True)
class MessageSpec:
    """One message of a protocol: its name and identifier, length, sender, signals and class."""

    name: str
    ident: int  # the protocol's identifier of the message (base ID, command ID, ...)
    length: int
    sender: str
    comment: str
    signals: tuple[Signal, ...]
    cls: type
    per_node: bool  # the class has a `node` field that the frame ID carries
    remote: bool = False  # a request sent as a remote frame (no data, DLC = length)

    def signal(self, name: str) -> Signal:
        for s in self.signals:
            if s.name == name:
                return s
        raise KeyError(f"{self.name} has no signal {name!r}")


@dataclass_transform(field_specifiers=(dataclasses.field, signal))
def wire_message(name: str, ident: int, length: int, *, sender: str, comment: str, remote: bool = False):
    """Class decorator: make the class a slotted dataclass and attach its MessageSpec as `WIRE`.

    Every field but `node` must be declared with `signal(...)`, in the order of the signals. A
    `remote` message is a request sent as a remote frame: no signals, its DLC the length of the
    answer it asks for (which has the same ID).
    """
    def wrap(cls: type) -> type:
        cls = dataclass(slots=True)(cls)
        signals, per_node = [], False
        for f in dataclasses.fields(cls):
            if f.name == "node" and not f.metadata:
                per_node = True
                continue
            sig = f.metadata.get("signal")
            if sig is None:
                raise TypeError(f"{cls.__name__}.{f.name}: a message field must be a signal(...)")
            signals.append(dataclasses.replace(sig, field=f.name))
        if remote and signals:
            raise TypeError(f"{name}: a remote request carries no signals")
        _check_layout(name, length, signals)
        cls.WIRE = MessageSpec(name, ident, length, sender, comment, tuple(signals), cls, per_node, remote)
        return cls
    return wrap


def _check_layout(name: str, length: int, signals: list[Signal]) -> None:
    used = 0
    for s in signals:
        if s.is_float and (s.length != 32 or s.start % 8):
            raise TypeError(f"{name}.{s.name}: a float signal is 32 bits on a byte boundary")
        if s.start < 0 or s.start + s.length > 8 * length:
            raise TypeError(f"{name}.{s.name}: bits {s.start}..{s.start + s.length - 1} outside {length} bytes")
        bits = ((1 << s.length) - 1) << s.start
        if used & bits:
            raise TypeError(f"{name}.{s.name}: overlaps another signal")
        used |= bits


@dataclass(frozen=True)
class Protocol:
    """A whole protocol: its messages and the rule that gives a message's frame ID for a node.

    `frame_id(ident, node)` gives the ID (11-bit, or 29-bit when `extended`); gateway-level
    messages (no `node` field) use node 0. `nodes` is the range of node numbers the protocol
    addresses.
    """

    name: str
    messages: tuple[MessageSpec, ...]
    nodes: range
    frame_id: Callable[[int, int], int]
    comment: str = ""
    extended: bool = False  # 29-bit identifiers

    def message(self, name: str) -> MessageSpec:
        for m in self.messages:
            if m.name == name:
                return m
        raise KeyError(f"protocol {self.name!r} has no message {name!r}")

    def signal_range(self, message: str, signal: str) -> tuple[float, float]:
        """(minimum, maximum) of a signal in its wire unit, e.g. ("COMMAND", "TargetTorque") in per
        mille: for code that must keep values inside what the wire carries."""
        return self.message(message).signal(signal).bounds()

    def bounds_of(self, conversion: Conversion) -> tuple[float, float] | None:
        """The wire range (in its wire unit) of the protocol's signal that carries this conversion,
        or None when the protocol has none (a float, or another quantity)."""
        for m in self.messages:
            for s in m.signals:
                if s.conversion is conversion:
                    return s.bounds()
        return None

    def frame_ids(self, node: int) -> dict[int, str]:
        """Every frame ID this protocol uses for one node (its per-node messages), with its name."""
        return {self.frame_id(m.ident, node): f"{m.name}_{node}" for m in self.messages if m.per_node and not m.remote}

    def shared_ids(self) -> dict[int, str]:
        """The frame IDs of the gateway-level messages, the same for every node."""
        return {self.frame_id(m.ident, 0): m.name for m in self.messages if not m.per_node and not m.remote}
