"""The motion software's stream of targets, checked and scaled. Sans-I/O: datagrams (or CAN
SETPOINT messages) and times in.

Every datagram is either taken or counted under the reason it was dropped (not_allowed,
unauthenticated, malformed, wrong_axis_count, not_finite, out_of_range, unsupported_version,
stale, other_source). A target outside its axis' soft limits is refused, never clipped into
motion; a taken one is scaled by the intensity about the park position. The stream is fresh
while the last taken datagram is younger than the timeout. Between samples each axis' target is
rebuilt by its interpolator (input.interpolation; see stream_interpolation): `target(name, t)`.

Who may move the cabin: datagrams only from the allowed addresses (input.allow, default this
host), and with a shared key (input.key_file) only signed ones with the right tag; SETPOINT
frames with a key only signed ones, fresh in the gateway's session (setpoint_mac). One sender
owns the stream: while the machine runs (`locked`), datagrams from another address are refused
and a sequence restart is refused, and either is an `interruption` the supervisor parks on;
while it does not run, a new sender or a restarted sequence simply starts a new stream. SETPOINT
frames name no sender: a second one on the bus shows as a second count interleaved with the
first, and is refused the same way (on_axis_setpoint).
"""

from __future__ import annotations

from collections import Counter
from typing import Callable

from gateway.config import MachineConfig
from gateway.protocol.alive import AliveCounter
from gateway.motion.setpoint_mac import SetpointVerifier, draw_session
from gateway.motion.setpoints import SetpointError, decode
from gateway.motion.stream_interpolation import CubicStream, HeldTarget


def _newer(seq: int, last: int) -> bool:
    return 0 < (seq - last) % (1 << 32) < (1 << 31)


RESTART_WINDOW = 64  # a sequence number this small, behind the last one, is the sender starting again
LOOPBACK = frozenset({"127.0.0.1", "::1", "localhost"})


def exposure(cfg, keyed: bool) -> str | None:
    """Why an input (InputConfig) lets anyone beyond this host move the cabin, or None: bound beyond
    this host with neither an allow-list beyond it nor a key; or SETPOINT frames on the bus
    without a key on a bus not declared closed (input.trusted_bus)."""
    if cfg.source == "can":
        if keyed or cfg.trusted_bus:
            return None
        return ("SETPOINT frames on the bus are unsigned (no input.key_file) and input.trusted_bus is not set: "
                "any node on the bus could move the cabin")
    if cfg.port != 0 and cfg.host not in LOOPBACK and not keyed and frozenset(cfg.allow) <= LOOPBACK:
        return (f"the motion input listens on {cfg.host}:{cfg.port} with neither input.allow (the motion PC's "
                "address) nor input.key_file: anyone on that network could move the cabin")
    return None


class SetpointInput:
    def __init__(self, cfg: MachineConfig, key: bytes | None = None, draw_session: Callable[[], int] = draw_session):
        self.cfg = cfg.input
        self.key = key
        # SETPOINT frames with a key: signed in a session the gateway's heartbeat announces; parked, a
        # node whose frames have all been refused for input.timeout (at least 3 heartbeats, so that a
        # sender has heard of the last session) draws a new one
        self.frame_signatures = (SetpointVerifier(key, max(cfg.input.timeout, 3.0 * cfg.heartbeat_period), draw_session)
                                 if key is not None and cfg.input.source == "can" else None)
        self.nodes = {n: a.node for n, a in cfg.axes.items()}
        self.allow = frozenset(cfg.input.allow)
        self.owner: tuple | None = None  # the sender of the current stream
        self.locked = False  # the machine runs on this stream: no other sender, no restart
        self.interruption: str | None = None  # why the running stream was broken (the supervisor parks)
        self.last_refused: str | None = None  # the last datagram refused, with its sender
        self.names = list(cfg.axes)
        self.motion = {n: a.motion for n, a in cfg.axes.items()}
        self.targets: dict[str, float] | None = None  # the last target taken per axis
        self.interpolators = {n: CubicStream(cfg.input.interpolation_margin) if cfg.input.interpolation == "b-spline"
                              else HeldTarget(cfg.input.timeout) for n in self.names}
        self._axis_t: dict[str, float] = {}  # when each axis' target last came
        self._counters = {n: AliveCounter() for n in self.names}  # CAN setpoints: a counter per axis
        self._probes: dict[str, tuple[AliveCounter, float]] = {}  # after two counts: one on trial, since when
        self.last_t: float | None = None
        self.last_sequence: int | None = None
        self.accepted = 0
        self.clipped = 0
        self.dropped: Counter[str] = Counter()

    @property
    def exposure(self) -> str | None:
        """Why anyone beyond this host could move the cabin through this input (None: nobody can)."""
        return exposure(self.cfg, self.key is not None)

    def _refuse(self, reason: str, source, detail: str = "") -> bool:
        self.dropped[reason] += 1
        self.last_refused = f"{reason}" + (f" from {source[0]}:{source[1]}" if source else "") + \
            (f": {detail}" if detail else "")
        return False

    def on_datagram(self, data: bytes, t: float, source: tuple | None = None) -> bool:
        """A UDP datagram with every axis' target, from `source` (address, port; None: unknown)."""
        if source is not None and source[0] not in self.allow:
            return self._refuse("not_allowed", source, f"not in input.allow ({', '.join(sorted(self.allow))})")
        try:
            sp = decode(data, len(self.names), self.cfg.format, self.key)
        except SetpointError as exc:
            return self._refuse(exc.reason, source, str(exc))
        host = source[0] if source is not None else None
        last, new = self.last_sequence, False  # new: this datagram, once taken, starts a new stream
        if self.owner is not None and host != self.owner:
            if self.locked:
                self.interruption = f"datagrams from a second sender ({host}) while running on {self.owner}'s"
                return self._refuse("other_source", source)
            last, new = None, True  # parked: a new sender starts a new stream
        if sp.sequence is not None and last is not None and not _newer(sp.sequence, last):
            restart = sp.sequence < RESTART_WINDOW <= last
            if restart and not self.locked:
                last, new = None, True  # the motion software started again: a new stream
            else:
                if restart:
                    self.interruption = "the motion software restarted its sequence numbers while running"
                return self._refuse("stale", source, f"sequence {sp.sequence} after {last}")
        values = []
        for name, value in zip(self.names, sp.targets):
            m = self.motion[name]
            if sp.kind == "text":
                value = m.soft_min + (value + 1.0) * 0.5 * (m.soft_max - m.soft_min)
            elif not m.soft_min <= value <= m.soft_max:
                return self._refuse("out_of_range", source, f"{name} {value:+.4f} rad is outside its soft limits "
                                    f"[{m.soft_min:g}, {m.soft_max:g}]")
            values.append(value)
        lost = 0
        if new:
            self._new_stream()
        elif sp.sequence is not None and last is not None:
            lost = (sp.sequence - last) % (1 << 32) - 1
        self.last_sequence = sp.sequence if sp.sequence is not None else last
        self.owner = host
        for name, value in zip(self.names, values):
            self._take(name, value, t, lost)
        self.last_t = t
        self.accepted += 1
        return True

    @property
    def session(self) -> int:
        """The session SETPOINT frames are signed in (the gateway's heartbeat carries it; 0: unsigned)."""
        return self.frame_signatures.session if self.frame_signatures is not None else 0

    def on_axis_setpoint(self, name: str, position: float, counter: int, t: float, mac: int = 0) -> bool:
        """One axis' SETPOINT frame from the bus (input.source = can), its counter per axis, mod 256
        (the alive-counter rule). With a key, only a frame signed in this session and ahead of its
        axis' count gets further (`mac`). The bus names no sender: a second one shows as a second
        count interleaved with the first. From then on no SETPOINT frame of that axis is taken;
        while the machine runs that, and a restarted count, is an interruption (the supervisor
        parks). Parked, a count that has run alone for input.timeout becomes the axis' stream again."""
        if self.frame_signatures is not None:
            node = self.nodes[name]
            refused = self.frame_signatures.check(node, position, counter, mac, t)
            if refused is not None:
                if self.frame_signatures.refused(node, t, parked=not self.locked):
                    self._new_session()
                return self._refuse(refused[0], None, refused[1])
        c = self._counters[name]
        if c.two_sources:
            if not self._alone(name, counter, t):
                return self._second_sender(name)
        else:
            restarts = c.restarts
            if not c.take(counter):
                if c.two_sources:
                    return self._second_sender(name)
                self.dropped["stale"] += 1
                return False
            if c.restarts != restarts:
                if self.locked:
                    self.interruption = f"the SETPOINT count of {name} restarted while running"
                    return self._refuse("stale", None, f"{name}: its SETPOINT count restarted")
                self.interpolators[name].reset()  # parked: a new stream
        m = self.motion[name]
        if not m.soft_min <= position <= m.soft_max:
            return self._refuse("out_of_range", None, f"{name} {position:+.4f} rad is outside its soft limits")
        self._take(name, position, t, self._counters[name].step - 1)
        self.last_t = min(self._axis_t.values()) if len(self._axis_t) == len(self.names) else None
        self.accepted += 1
        return True

    def _second_sender(self, name: str) -> bool:
        """A SETPOINT frame of an axis two counts are seen on: refused; running, an interruption."""
        if self.locked:
            self.interruption = f"SETPOINT frames for {name} from two senders on the bus while running"
        return self._refuse("other_source", None, f"{name}: SETPOINT frames from two senders on the bus "
                            "(two interleaved counts)")

    def _alone(self, name: str, counter: int, t: float) -> bool:
        """Two counts were seen on this axis: True once, parked, one count has run alone (every
        frame one that count takes) for input.timeout; it becomes the axis' counter, a new stream."""
        if self.locked:
            return False
        probe, since = self._probes.get(name, (None, t))
        if probe is None or not probe.take(counter) or probe.two_sources:
            probe, since = AliveCounter(), t
            probe.take(counter)
        if t - since < self.cfg.timeout:
            self._probes[name] = (probe, since)
            return False
        del self._probes[name]
        self._counters[name] = probe
        self.interpolators[name].reset()
        return True

    def _new_stream(self) -> None:
        for interpolator in self.interpolators.values():
            interpolator.reset()

    def _new_session(self) -> None:
        """Signed SETPOINT frames start a new session: a new stream, whose counts start at 0."""
        self._new_stream()
        self._counters = {n: AliveCounter() for n in self.names}
        self._probes.clear()

    def _take(self, name: str, value: float, t: float, lost: int = 0) -> None:
        """Scale by the intensity about the park position, clip to the soft limits, hand to the axis'
        interpolator (a sample after a silence longer than the timeout starts its curve again)."""
        m = self.motion[name]
        value = m.park_position + self.cfg.intensity * (value - m.park_position)
        clipped = min(m.soft_max, max(m.soft_min, value))
        self.clipped += clipped != value
        last_t = self._axis_t.get(name)
        interpolator = self.interpolators[name]
        if last_t is not None and t - last_t > self.cfg.timeout:
            interpolator.reset()
        interpolator.add(clipped, t, lost)
        if self.targets is None:
            self.targets = {n: m.park_position for n, m in self.motion.items()}
        self.targets[name] = clipped
        self._axis_t[name] = t

    def target(self, name: str, t: float) -> tuple[float, float, float]:
        """(position, velocity, acceleration) of the axis' target at t, rebuilt from the samples taken."""
        return self.interpolators[name].at(t)

    @property
    def period(self) -> float | None:
        """s between the stream's samples (the slowest axis'; None: not known, or not measured)."""
        periods = [p for p in (i.period for i in self.interpolators.values()) if p is not None]
        return max(periods) if periods else None

    @property
    def latency(self) -> float | None:
        """s the rebuilt targets run behind the newest samples (the most of any axis; None: not known yet)."""
        latencies = [i.latency for i in self.interpolators.values()]
        known = [x for x in latencies if x is not None]
        return max(known) if len(known) == len(latencies) else None

    def fresh(self, t: float) -> bool:
        """Every axis has a target younger than the timeout."""
        return (len(self._axis_t) == len(self.names)
                and all(t - at <= self.cfg.timeout for at in self._axis_t.values()))

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())
