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
        self.names = tuple(f.name for f in fields)
        self._unpack = self._compile_unpack(fields)
        self._pack = self._compile_pack(fields)

    # Each message gets its own decode and encode function, generated once from its fields: one
    # expression per field and no loop, which is most of the per-frame cost of a generic packer.
    def _compile_unpack(self, fields):
        lines = ["def unpack(data):", "    raw = int.from_bytes(data, 'little')"]
        out = []
        for k, f in enumerate(fields):
            lines.append(f"    v{k} = (raw >> {f.start}) & {f.mask}")
            if f.signed:
                lines.append(f"    if v{k} & {1 << (f.length - 1)}: v{k} -= {1 << f.length}")
            out.append(f"v{k} * {f.scale!r} + {f.offset!r}" if (f.scale, f.offset) != (1, 0) else f"v{k}")
        lines.append(f"    return ({', '.join(out)},)")
        return _compiled("\n".join(lines), "unpack", {})

    def _compile_pack(self, fields):
        env = {"LayoutError": LayoutError}
        lines = ["def pack(values):", "    raw = 0"]
        for k, f in enumerate(fields):
            env[f"choices{k}"] = f.choices
            low = "-inf" if f.minimum is None else repr(f.minimum)
            high = "inf" if f.maximum is None else repr(f.maximum)
            lines += [f"    value = values[{k}]",
                      "    try:",
                      f"        r = round((value - {f.offset!r}) / {f.scale!r})",
                      "    except (ValueError, OverflowError, TypeError):",
                      f"        raise LayoutError(f'the value {{value!r}} does not fit signal \"{f.name}\"') from None",
                      f"    if (value < {low} or value > {high}) and r not in choices{k}:",
                      f"        raise LayoutError(f'the value {{value}} does not fit signal \"{f.name}\"')",
                      f"    raw |= (r & {f.mask}) << {f.start}"]
        lines.append(f"    return raw.to_bytes({self.length}, 'little')")
        env["inf"] = float("inf")
        return _compiled("\n".join(lines), "pack", env)

    def unpack(self, data) -> tuple:
        """The signals' physical values, in the DBC's signal order."""
        return self._unpack(data)

    def pack(self, values) -> bytes:
        """The payload of the signals' values given in the DBC's signal order."""
        return self._pack(values)

    def decode(self, data) -> dict:
        return dict(zip(self.names, self._unpack(data)))

    def encode(self, values: dict) -> bytes:
        return self._pack(tuple(values[n] for n in self.names))


def _compiled(source: str, name: str, env: dict):
    exec(compile(source, f"<lashgate layout {name}>", "exec"), env)
    return env[name]
