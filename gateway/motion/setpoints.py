"""Setpoint datagrams from the motion software. Sans-I/O: bytes in, targets or a counted reason out.

Native datagram, version 1 (little-endian, 12 + 4·n bytes):

    offset  size  field
    0       4     magic b"LGSP"
    4       1     version = 1
    5       1     n, number of axes (1..6), in the config's axis order
    6       2     flags (reserved, 0)
    8       4     sequence number (u32, increasing; wraps)
    12      4·n   targets, float32, rad at the load side relative to the axis' zero

Native datagram, version 2: version 1's fields with version = 2, followed by a 16-byte tag, the
first 16 bytes of HMAC-SHA256(key, every byte before the tag). A gateway with a shared key
(input.key_file) takes only these, and only with the right tag.

Text form (what FlyPT Mover and SimTools can be set to send): ASCII numbers, one per axis in
the config's order, separated by commas, semicolons, spaces or tabs, optionally labelled
(`A1=0.25`), ended by CR/LF or nothing. Each is the fraction of the axis' stroke in [−1, 1]
(−1 → soft_min, +1 → soft_max, 0 → midway). Text has no sequence number; datagrams are taken
in arrival order.
"""

from __future__ import annotations

import hashlib
import hmac
import math
import re
import struct
from dataclasses import dataclass

MAGIC = b"LGSP"
VERSION = 1
SIGNED_VERSION = 2
TAG = 16  # bytes of HMAC-SHA256 a signed datagram carries
HEADER = struct.Struct("<4sBBHI")
MAX_AXES = 6
MAX_TEXT = 512
_LABEL = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*[=:]")


class SetpointError(ValueError):
    """A datagram that is not a valid setpoint; `reason` is the counter it goes to."""

    def __init__(self, reason: str, detail: str):
        self.reason = reason
        super().__init__(f"{reason}: {detail}")


@dataclass(frozen=True)
class Setpoint:
    targets: tuple[float, ...]  # native: rad; text: stroke fractions in [−1, 1]
    sequence: int | None
    kind: str  # "native" or "text"


def encode_native(targets, sequence: int, key: bytes | None = None) -> bytes:
    """The native datagram (for senders and tests); signed (version 2) with a key."""
    version = VERSION if key is None else SIGNED_VERSION
    body = HEADER.pack(MAGIC, version, len(targets), 0, sequence & 0xFFFFFFFF) + struct.pack(
        f"<{len(targets)}f", *targets)
    return body if key is None else body + tag(key, body)


def tag(key: bytes, body: bytes) -> bytes:
    return hmac.new(key, body, hashlib.sha256).digest()[:TAG]


def decode(data: bytes, axes: int, fmt: str = "auto", key: bytes | None = None) -> Setpoint:
    """The setpoint of a datagram; with a key only a signed native datagram with the right tag."""
    if fmt == "native" or (fmt == "auto" and data[:4] == MAGIC):
        if key is not None:
            return _native(_verified(data, key), axes, SIGNED_VERSION)
        return _native(data, axes)
    if key is not None:
        raise SetpointError("unauthenticated", "a text datagram carries no tag, and this input has a shared key")
    return _text(data, axes)


def _verified(data: bytes, key: bytes) -> bytes:
    if len(data) < HEADER.size + TAG or data[4] != SIGNED_VERSION:
        raise SetpointError("unauthenticated", "not a signed datagram (version 2), and this input has a shared key")
    body, got = data[:-TAG], data[-TAG:]
    if not hmac.compare_digest(tag(key, body), got):
        raise SetpointError("unauthenticated", "the tag does not match: another key, or a changed datagram")
    return body


def _native(data: bytes, axes: int, expected: int = VERSION) -> Setpoint:
    if len(data) < HEADER.size:
        raise SetpointError("malformed", f"{len(data)} bytes, shorter than the {HEADER.size}-byte header")
    magic, version, n, _flags, seq = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise SetpointError("malformed", "not a lashgate datagram (magic)")
    if version != expected:
        raise SetpointError("unsupported_version", f"version {version}, this gateway speaks {expected}"
                            + (" (2 is a signed datagram: give the gateway input.key_file)" if version == 2 else ""))
    if n != axes:
        raise SetpointError("wrong_axis_count", f"{n} axes, the machine has {axes}")
    if len(data) != HEADER.size + 4 * n:
        raise SetpointError("malformed", f"{len(data)} bytes for {n} axes (expected {HEADER.size + 4 * n})")
    targets = struct.unpack_from(f"<{n}f", data, HEADER.size)
    if not all(math.isfinite(v) for v in targets):
        raise SetpointError("not_finite", "a target is NaN or infinite")
    return Setpoint(tuple(targets), seq, "native")


def _text(data: bytes, axes: int) -> Setpoint:
    if len(data) > MAX_TEXT:
        raise SetpointError("malformed", f"{len(data)} bytes of text, more than {MAX_TEXT}")
    try:
        text = data.decode("ascii")
    except UnicodeDecodeError:
        raise SetpointError("malformed", "not ASCII text") from None
    fields = [f for f in re.split(r"[,;\s]+", text.strip()) if f]
    if len(fields) != axes:
        raise SetpointError("wrong_axis_count", f"{len(fields)} values, the machine has {axes}")
    values = []
    for f in fields:
        f = _LABEL.sub("", f)
        try:
            v = float(f)
        except ValueError:
            raise SetpointError("malformed", f"not a number: {f[:20]!r}") from None
        if not math.isfinite(v):
            raise SetpointError("not_finite", f"{f[:20]!r}")
        if not -1.0 <= v <= 1.0:
            raise SetpointError("out_of_range", f"{v!r} is outside the stroke fraction [-1, 1]")
        values.append(v)
    return Setpoint(tuple(values), None, "text")
