"""Codec: CAN frames to typed messages in SI units and back, compiled from a protocol description.

This is the only module that packs bits. For every message of the protocol (gateway.protocol.model)
there is a decode and an encode function with one expression per signal and no loop, generated
from the description (gateway.protocol.codegen: the built-in protocols' are in the checked-in
gateway/protocol/wire_functions.py, which a compiled build compiles; any other protocol's are
generated once per process). A Codec binds them to each configured node's scaling (encoder
counts per revolution, gear ratio, rated torque), so building one costs microseconds, not a DBC
parse. The results are bit-identical to cantools reading the generated DBC (tests/test_codec.py
checks every message over the full raw ranges).
"""

from __future__ import annotations

import sys
from functools import lru_cache
from importlib import import_module
from typing import Callable, Mapping

import can

from gateway.protocol.codegen import DECODE, ENCODE, factory_name, run_unit, unit_digest, unit_objects
from gateway.protocol.model import (LOAD_ANGLE, LOAD_ANGLE_IF_ANY, MOTOR_ANGLE, DecodeError, EncodeError, MessageSpec,
                                     NodeScaling, Protocol)
from gateway.protocol.native import NATIVE, Message


class Codec:
    """Encode and decode the frames of one protocol for the configured nodes."""

    def __init__(self, scalings: Mapping[int, NodeScaling], protocol: Protocol = NATIVE):
        self.protocol = protocol
        self.scalings = dict(scalings)
        for node in self.scalings:
            if node not in protocol.nodes:
                raise ValueError(f"node {node} is outside the {protocol.name} protocol's nodes "
                                 f"{protocol.nodes.start}..{protocol.nodes.stop - 1}")
        self._ids: dict[int, tuple[str, int]] = {}  # every protocol ID: (message name, node)
        self._lengths: dict[int, int] = {}
        self._decoders: dict[int, tuple[str, int, Callable]] = {}  # configured IDs only
        self._requests: dict[int, tuple[str, int, Callable]] = {}  # remote frames: the requests of an ID
        self._encoders: dict[tuple[type, int], tuple[int, int, Callable | None]] = {}
        # what an encoder was made of, and the same encoder run by the interpreter (keyed as a
        # message's class and node come: the node as the message holds it, 1.0 as well as 1)
        self._units: dict[tuple[type, object], tuple[MessageSpec, str, dict]] = {}
        self._interpreted: dict[tuple[type, object], Callable] = {}
        for spec in protocol.messages:
            if spec.remote:
                for node in self.scalings if spec.per_node else [0]:
                    self._bind_request(spec, node)
                continue
            if not spec.per_node:
                self._ids[protocol.frame_id(spec.ident, 0)] = (spec.name, 0)
                self._lengths[protocol.frame_id(spec.ident, 0)] = spec.length
                self._bind(spec, 0, None)
                continue
            for node in protocol.nodes:
                self._ids[protocol.frame_id(spec.ident, node)] = (spec.name, node)
                self._lengths[protocol.frame_id(spec.ident, node)] = spec.length
            for node, scaling in self.scalings.items():
                self._bind(spec, node, scaling)

    def _bind_request(self, spec: MessageSpec, node: int) -> None:
        frame_id = self.protocol.frame_id(spec.ident, node)
        label = f"{spec.name}_{node}" if spec.per_node else spec.name
        args = (node,) if spec.per_node else ()
        self._requests[frame_id] = (label, spec.length, lambda _data, _a=args, _c=spec.cls: _c(*_a))
        self._encoders[(spec.cls, node)] = (frame_id, spec.length, None)

    def _bind(self, spec: MessageSpec, node: int, scaling: NodeScaling | None) -> None:
        frame_id = self.protocol.frame_id(spec.ident, node)
        label = f"{spec.name}_{node}" if spec.per_node else spec.name
        missing = next((f"node {node} {why}" for s in spec.signals
                        if (why := s.conversion.needs(scaling)) is not None), None)
        if missing:
            decode, encode = _refusing(DecodeError, f"{label}: {missing}"), _refusing(EncodeError, missing)
        else:
            constants = {}
            for s in spec.signals:
                constants.update(s.conversion.constants(scaling))
            decode = _factory(DECODE, spec)(label, node, **constants)
            encode = _factory(ENCODE, spec)(label, **constants)
            self._units[(spec.cls, node)] = (spec, label, constants)
        self._decoders[frame_id] = (label, spec.length, decode)
        self._encoders[(spec.cls, node)] = (frame_id, spec.length, encode)

    # ------------------------------------------------------------------ spans
    def position_span(self, node: int) -> float:
        """Output angle (rad) after which the motor position wraps (0: it does not, e.g. a float)."""
        return self._span(MOTOR_ANGLE) * self._scaling(node).motor_rad_per_count

    def load_position_span(self, node: int) -> float:
        return self._span(LOAD_ANGLE, LOAD_ANGLE_IF_ANY) * self._scaling(node).load_rad_per_count

    def _span(self, *conversions) -> int:
        """Counts after which a wrapping counter signal of these conversions wraps (0: none has it)."""
        for spec in self.protocol.messages:
            for s in spec.signals:
                if s.conversion in conversions and s.conversion.wraps and not s.is_float:
                    return 1 << s.length
        return 0

    def _scaling(self, node: int) -> NodeScaling:
        try:
            return self.scalings[node]
        except KeyError:
            raise EncodeError(f"node {node} is not configured") from None

    def frame_id(self, kind: str, node: int = 0) -> int:
        """The arbitration ID of a message kind for a node (0 for SYNC and the gateway heartbeat)."""
        for frame_id, entry in self._ids.items():
            if entry == (kind, node):
                return frame_id
        raise EncodeError(f"no {kind} message for node {node}")

    def identify(self, frame_id: int) -> tuple[str, int] | None:
        """(message kind, node) of a protocol frame ID, e.g. ("FEEDBACK", 2); None outside the protocol."""
        return self._ids.get(frame_id)

    def frame_lengths(self) -> dict[int, int]:
        """Every frame ID of the protocol (all its nodes) with its payload length."""
        return dict(self._lengths)

    # ----------------------------------------------------------------- decode
    def decode(self, frame: can.Message) -> Message | None:
        """The typed message of a frame; None for an ID outside the protocol or an unconfigured node.

        Raises DecodeError for a frame with the protocol's ID but the wrong length, flags or values.
        """
        if frame.is_remote_frame and not frame.is_extended_id and frame.arbitration_id in self._requests:
            label, length, request = self._requests[frame.arbitration_id]
            return request(None)
        entry = self._decoders.get(frame.arbitration_id)
        if entry is None or frame.is_extended_id != self.protocol.extended:
            return None
        label, length, decode = entry
        if frame.is_error_frame or frame.is_remote_frame:
            raise DecodeError(f"{label}: error or remote frame")
        if len(frame.data) != length:
            raise DecodeError(f"{label}: DLC {len(frame.data)}, expected {length}")
        return decode(frame.data)

    # ----------------------------------------------------------------- encode
    def encode(self, msg: Message, timestamp: float = 0.0) -> can.Message:
        """The frame of a typed message. Raises EncodeError if a value does not fit its signal."""
        cls = type(msg)
        node = getattr(msg, "node", 0)
        entry = self._encoders.get((cls, node))
        if entry is None:
            spec = getattr(cls, "WIRE", None)
            if spec is None or spec not in self.protocol.messages:
                raise EncodeError(f"not a {self.protocol.name} message: {msg!r}")
            raise EncodeError(f"{spec.name}: node {node} is not configured")
        frame_id, length, encode = entry
        if encode is None:  # a request: a remote frame asking for `length` bytes
            return can.Message(arbitration_id=frame_id, is_remote_frame=True, is_extended_id=False,
                               timestamp=timestamp, dlc=length)
        try:
            data = encode(msg)
        except TypeError:  # compiled: a field not of its declared type; the interpreter's reading of it
            data = self._interpreted_encoder(cls, node)(msg)
        return can.Message(arbitration_id=frame_id, data=data, is_extended_id=self.protocol.extended,
                           timestamp=timestamp, dlc=length)

    def _interpreted_encoder(self, cls: type, node: object) -> Callable:
        """The message's encoder from its unit run by the interpreter, which takes and refuses what
        the sources do (an int in a bool field, a float counter; None is an EncodeError)."""
        encode = self._interpreted.get((cls, node))
        if encode is None:
            spec, label, constants = self._units[(cls, node)]
            encode = self._interpreted[(cls, node)] = run_unit(ENCODE, spec)(label, **constants)
        return encode


def _refusing(error: type[Exception], reason: str) -> Callable:
    def refuse(_):
        raise error(reason)
    return refuse


# ----------------------------------------------------------------------------- the functions
@lru_cache(maxsize=None)
def _factory(kind: str, spec: MessageSpec) -> Callable:
    """The message's decode or encode factory (gateway.protocol.codegen): the generated module's,
    where it holds this very unit (the same text and the same classes), else the unit run here."""
    name = factory_name(kind, spec)
    entry = _generated().get(name)
    if entry is not None and entry[1] == unit_digest(kind, spec):
        module = sys.modules[_GENERATED]
        if all(getattr(module, alias, None) is obj for alias, obj in unit_objects(kind, spec).items()):
            return entry[0]
    return run_unit(kind, spec)


_GENERATED = "gateway.protocol.wire_functions"


def _generated() -> dict:
    return import_module(_GENERATED).FACTORIES
