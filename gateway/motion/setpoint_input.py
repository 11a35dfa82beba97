"""The motion software's stream of targets, checked and scaled. Sans-I/O: datagrams and times in.

Every datagram is either taken or counted under the reason it was dropped (malformed,
wrong_axis_count, not_finite, out_of_range, unsupported_version, stale). A taken target is
scaled by the intensity about the park position and clipped to the soft limits (clips are
counted); it never moves the cabin outside them. The stream is fresh while the last taken
datagram is younger than the timeout.
"""

from __future__ import annotations

from collections import Counter

from gateway.config import MachineConfig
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
        self.last_t: float | None = None
        self.last_sequence: int | None = None
        self.accepted = 0
        self.clipped = 0
        self.dropped: Counter[str] = Counter()

    def on_datagram(self, data: bytes, t: float) -> bool:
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
        targets = {}
        for name, value in zip(self.names, sp.targets):
            m = self.motion[name]
            if sp.kind == "text":
                value = m.soft_min + (value + 1.0) * 0.5 * (m.soft_max - m.soft_min)
            value = m.park_position + self.cfg.intensity * (value - m.park_position)
            clipped = min(m.soft_max, max(m.soft_min, value))
            self.clipped += clipped != value
            targets[name] = clipped
        if self.targets is not None and self.last_t is not None and t > self.last_t:
            gap = t - self.last_t
            self.velocities = {n: (targets[n] - self.targets[n]) / gap if gap <= self.cfg.timeout else 0.0
                               for n in self.names}
        self.targets, self.last_t = targets, t
        self.accepted += 1
        return True

    def fresh(self, t: float) -> bool:
        return self.last_t is not None and t - self.last_t <= self.cfg.timeout

    @property
    def dropped_total(self) -> int:
        return sum(self.dropped.values())
