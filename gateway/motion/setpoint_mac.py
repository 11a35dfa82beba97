"""Signed SETPOINT frames: input.source = can with a shared key (input.key_file). Sans-I/O.

A classic CAN frame has no room for the datagram's 16-byte tag. A SETPOINT frame carries what
automotive secure on-board communication (AUTOSAR SecOC) carries instead: a MAC truncated to 24
bits, over a freshness value of which the frame holds only the low byte (its SetpointCounter).

- Session. The gateway draws a random 32-bit number and announces it in its heartbeat
  (SetpointSession). The session key is HMAC-SHA256(key, "lashgate SETPOINT session" ‖ session).
  A sender that sees a new session starts every axis' count at 0.
- Freshness. Each axis' whole count runs on through the session. The gateway keeps the last one
  it took and adds the counter's step (1 to 127, mod 256); a frame whose counter is not ahead of
  it is stale.
- MAC. The first 3 bytes of HMAC-SHA256(session key, node ‖ target in wire units (int32) ‖ whole
  count (u64)).

So a frame recorded earlier in the session fails (its count is behind), a frame of an earlier
session fails (another session key), and a forger without the key matches one MAC in 16.7
million tries, every miss counted. None of these moves the verifier's counts, so none can
shift the real stream off its count. A sender that restarted its count (or lost 128 frames in
a row) fails too, for good: while the machine is parked, a node whose frames have all been
refused for `hold` makes the gateway draw a new session, which the sender then follows. While
it runs, refused frames are only counted (the stream's silence parks it, as any loss of input
does). A rogue whose frames are refused beside a stream that is taken draws no new session.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
import struct
from typing import Callable

from gateway.protocol.native import NATIVE, AxisSetpoint, GatewayHeartbeat

_SETPOINT = next(m for m in NATIVE.messages if m.name == "SETPOINT")
POSITION_QUANTUM = _SETPOINT.signal("TargetPosition").factor  # rad per count of the wire's target
COUNTER_SPAN = 1 << _SETPOINT.signal("SetpointCounter").length
MAC_BYTES = _SETPOINT.signal("SetpointMac").length // 8
_BODY = struct.Struct("<BiQ")  # node, target in wire units, whole count
_SESSION_LABEL = b"lashgate SETPOINT session"


def draw_session() -> int:
    """A random, nonzero session number (0 on the wire means: no session, no key)."""
    return secrets.randbits(32) or 1


def session_key(key: bytes, session: int) -> bytes:
    return hmac.new(key, _SESSION_LABEL + session.to_bytes(4, "little"), hashlib.sha256).digest()


def setpoint_mac(key_of_session: bytes, node: int, position: float, count: int) -> int:
    """The SetpointMac of a target (rad) with this whole count. Raises ValueError for a target the
    frame cannot carry."""
    raw = round(position / POSITION_QUANTUM)
    if not -(1 << 31) <= raw < (1 << 31):
        raise ValueError(f"target {position!r} rad is outside what a SETPOINT frame carries")
    digest = hmac.new(key_of_session, _BODY.pack(node, raw, count), hashlib.sha256).digest()
    return int.from_bytes(digest[:MAC_BYTES], "little")


class SetpointSigner:
    """The sender's side (motion hardware on the bus, the tests): follows the gateway's session
    from its heartbeats and signs each axis' setpoints in order."""

    def __init__(self, key: bytes):
        self.key = key
        self.session: int | None = None
        self._key_of_session: bytes | None = None
        self._counts: dict[int, int] = {}

    def on_heartbeat(self, hb: GatewayHeartbeat) -> None:
        if hb.session and hb.session != self.session:
            self.session, self._key_of_session = hb.session, session_key(self.key, hb.session)
            self._counts = {}

    def sign(self, node: int, position: float) -> AxisSetpoint | None:
        """The next SETPOINT of this node; None until a heartbeat has named the session."""
        if self._key_of_session is None:
            return None
        count = self._counts.get(node, 0)
        mac = setpoint_mac(self._key_of_session, node, position, count)
        self._counts[node] = count + 1
        return AxisSetpoint(node, position, count % COUNTER_SPAN, mac)


class SetpointVerifier:
    """The gateway's side: the session it announces, and each node's whole count in it."""

    def __init__(self, key: bytes, hold: float, draw: Callable[[], int] = draw_session):
        self.key, self.hold, self._draw = key, hold, draw
        self.sessions = 0  # sessions drawn so far
        self._new_session(None)

    def _new_session(self, t: float | None) -> None:
        self.session = self._draw() & 0xFFFFFFFF or 1
        self._key_of_session = session_key(self.key, self.session)
        self._counts: dict[int, int] = {}
        self._taken: dict[int, float] = {}  # node -> when its last frame was taken
        self._since = t
        self.sessions += 1

    def check(self, node: int, position: float, counter: int, mac: int, t: float) -> tuple[str, str] | None:
        """None for a frame signed in this session and ahead of the node's count (which it then
        advances); else (reason, detail): stale or unauthenticated."""
        last = self._counts.get(node)
        if last is None:
            count = counter  # the first of this session: the sender started at 0
        else:
            step = (counter - last) % COUNTER_SPAN
            if not 0 < step < COUNTER_SPAN // 2:
                return "stale", f"node {node}: counter {counter} is not ahead of the session's count"
            count = last + step
        try:
            expected = setpoint_mac(self._key_of_session, node, position, count)
        except ValueError as exc:
            return "unauthenticated", str(exc)
        if not hmac.compare_digest(expected.to_bytes(MAC_BYTES, "little"), mac.to_bytes(MAC_BYTES, "little")):
            return "unauthenticated", (f"node {node}: the MAC does not match (another key, another session, "
                                       "or a changed frame)")
        self._counts[node] = count
        self._taken[node] = t
        return None

    def refused(self, node: int, t: float, parked: bool) -> bool:
        """A frame of `node` was refused at t. Parked, with none of the node's frames taken for
        `hold` (nor a new session drawn), a new session: True."""
        taken = self._taken.get(node, self._since)
        if parked and (taken is None or t - taken >= self.hold):
            self._new_session(t)
            return True
        return False
