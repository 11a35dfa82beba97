"""The motion software's stream of targets, checked and scaled. Sans-I/O: datagrams (or CAN
SETPOINT messages) and times in.

Every datagram is either taken or counted under the reason it was dropped (malformed,
wrong_axis_count, not_finite, out_of_range, unsupported_version, stale). A taken target is
scaled by the intensity about the park position and clipped to the soft limits (clips are
counted); it never moves the cabin outside them. The stream is fresh while the last taken
datagram is younger than the timeout.
"""

from __future__ import annotations

from collections import Counter

from gateway.config import MachineConfig
from gateway.protocol.alive import AliveCounter
from gateway.motion.setpoints import SetpointError, decode


def _newer(seq: int, last: int) -> bool:
    return 0 < (seq - last) % (1 << 32) < (1 << 31)


class SetpointInput:
    def __init__(self, cfg: MachineConfig):
        self.cfg = cfg.input
        self.names = list(cfg.axes)
        self.motion = {n: a.motion for n, a in cfg.axes.items()}
        self.targets: dict[str, float] | None = None
        self.velocities: dict[str, float] = {n: 0.0 for n in self.names}  # rad/s, from the last two targets
        self._axis_t: dict[str, float] = {}  # when each axis' target last came
        self._counters = {n: AliveCounter() for n in self.names}  # CAN setpoints: a counter per axis
        self.last_t: float | None = None
        self.last_sequence: int | None = None
        self.accepted = 0
        self.clipped = 0
        self.dropped: Counter[str] = Counter()

    def on_datagram(self, data: bytes, t: float) -> bool:
        """A UDP datagram with every axis' target."""
        try:
            sp = decode(data, len(self.names), self.cfg.format)
        except SetpointError as exc:
            self.dropped[exc.reason] += 1
            return False
        if sp.sequence is not None:
            if self.last_sequence is not None and not _newer(sp.sequence, self.last_sequence):
                self.dropped["stale"] += 1
                return False
            self.last_sequence = sp.sequence
        for name, value in zip(self.names, sp.targets):
            m = self.motion[name]
            if sp.kind == "text":
                value = m.soft_min + (value + 1.0) * 0.5 * (m.soft_max - m.soft_min)
            self._take(name, value, t)
        self.last_t = t
        self.accepted += 1
        return True

    def on_axis_setpoint(self, name: str, position: float, counter: int, t: float) -> bool:
        """One axis' SETPOINT frame from the bus (input.source = can); counters are per axis, mod 256."""
        if not self._counters[name].take(counter):
            self.dropped["stale"] += 1
            return False
        self._take(name, position, t)
        self.last_t = min(self._axis_t.values()) if len(self._axis_t) == len(self.names) else None
        self.accepted += 1
        return True

    def _take(self, name: str, value: float, t: float) -> None:
        """Scale by the intensity about the park position, clip to the soft limits, keep with its speed."""
        m = self.motion[name]
        value = m.park_position + self.cfg.intensity * (value - m.park_position)
        clipped = min(m.soft_max, max(m.soft_min, value))
        self.clipped += clipped != value
        last_t = self._axis_t.get(name)
        if self.targets is not None and name in self.targets and last_t is not None and t > last_t:
            gap = t - last_t
            self.velocities[name] = (clipped - self.targets[name]) / gap if gap <= self.cfg.timeout else 0.0
        if self.targets is None:
            self.targets = {n: m.park_position for n, m in self.motion.items()}
        self.targets[name] = clipped
        self._axis_t[name] = t

    def fresh(self, t: float) -> bool:
        """Every axis has a target younger than the timeout."""
        return (len(self._axis_t) == len(self.names)
                and all(t - at <= self.cfg.timeout for at in self._axis_t.values()))

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())
