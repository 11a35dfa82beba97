"""Bit packing of one DBC message, compiled once from cantools' reading of the DBC.

cantools reads the DBC (layouts, scales, ranges); the per-frame packing is done here, on one
Python int, because cantools' generic encode/decode costs tens of µs a frame and the gateway
handles thousands a second. The results are bit-identical to cantools' `encode(..., scaling=True,
strict=True)` and `decode(..., decode_choices=False, scaling=True)` (tests/test_codec.py checks
this on every message over the full raw ranges). Only little-endian, non-multiplexed integer
signals, which is all the lashgate DBC has.
"""

from __future__ import annotations

from dataclasses import dataclass


class LayoutError(ValueError):
    """A value that does not fit its signal (cantools' strict encode would refuse it too)."""


@dataclass(frozen=True, slots=True)
class _Field:
    name: str
    start: int
    length: int
    signed: bool
    scale: float
    offset: float
    minimum: float | None  # the range cantools' strict check allows: the DBC's, widened by 1e-6 of a step
    maximum: float | None
    choices: frozenset  # raw values in the value table pass without a range check, as in cantools

    @property
    def mask(self) -> int:
        return (1 << self.length) - 1


class BitLayout:
    def __init__(self, message):
        if message.is_multiplexed():
            raise ValueError(f"{message.name}: multiplexed messages are not supported")
        fields = []
        for s in message.signals:
            if s.byte_order != "little_endian" or s.is_float:
                raise ValueError(f"{message.name}.{s.name}: only little-endian integer signals are supported")
            slack = abs(s.scale) * 1e-6
            fields.append(_Field(s.name, s.start, s.length, s.is_signed, s.scale, s.offset,
                                 None if s.minimum is None else s.minimum - slack,
                                 None if s.maximum is None else s.maximum + slack,
                                 frozenset(s.choices or ())))
        self.name, self.length, self.frame_id = message.name, message.length, message.frame_id
        # per field: (name, start, mask, sign bit or 0, scale, offset) for decoding, and
        # (name, start, mask, scale, offset, low, high, choices) for encoding
        self._plan = tuple((f.name, f.start, f.mask, (1 << (f.length - 1)) if f.signed else 0, f.scale, f.offset)
                           for f in fields)
        inf = float("inf")
        self._encode_plan = tuple((f.name, f.start, f.mask, f.scale, f.offset,
                                   -inf if f.minimum is None else f.minimum, inf if f.maximum is None else f.maximum,
                                   f.choices) for f in fields)

    def decode(self, data) -> dict:
        raw = int.from_bytes(data, "little")
        out = {}
        for name, start, mask, sign, scale, offset in self._plan:
            v = (raw >> start) & mask
            if sign and v & sign:
                v -= sign << 1
            out[name] = v * scale + offset
        return out

    def encode(self, values: dict) -> bytes:
        raw = 0
        for name, start, mask, scale, offset, low, high, choices in self._encode_plan:
            value = values[name]
            try:
                r = round((value - offset) / scale)
            except (ValueError, OverflowError, TypeError):  # NaN, infinity, not a number
                raise LayoutError(f'the value {value!r} does not fit signal "{name}"') from None
            if (value < low or value > high) and r not in choices:
                raise LayoutError(f'the value {value} does not fit signal "{name}"')
            raw |= (r & mask) << start
        return raw.to_bytes(self.length, "little")
