"""Lock-step runner: cores exchange encoded frames under a simulated clock.

Every frame a core returns is delivered to every other core (a CAN bus is a broadcast medium)
after `latency` seconds, plus a uniform jitter, unless the seeded loss draw drops it. The jitter
never reorders one sender's frames (a CAN bus is one wire, first in first out: a frame waits for
the one before it); reordering is a fault to inject (emulator.faults), not the link. Ticks and
deliveries are events in one queue ordered by time and then by insertion, so two runs with the
same inputs are identical.
"""

from __future__ import annotations

import heapq
import random
from dataclasses import dataclass
from typing import Callable

import can

from gateway.runners.node import Core, blame


@dataclass(frozen=True)
class LinkModel:
    latency: float = 50e-6  # s, from send to delivery (a 100-bit frame at 1 Mbit/s is 0.1 ms)
    jitter: float = 0.0  # s, uniform extra delay (one sender's frames stay in order)
    loss: float = 0.0  # probability that a frame is lost
    seed: int = 0


@dataclass
class _Node:
    core: Core
    period: float
    phase: float
    ticks: int = 0
    after_tick: Callable[[], None] | None = None  # the core's, if it has one (runners.node)


class LockStep:
    def __init__(self, link: LinkModel = LinkModel()):
        self.link = link
        self._rng = random.Random(link.seed)
        self._nodes: list[_Node] = []
        self._queue: list[tuple[float, int, int, can.Message | None]] = []
        self._seq = 0
        self._last_due: dict[tuple[int, int], float] = {}  # (sender, receiver) -> its last frame's delivery
        self.t = 0.0
        self.frames_delivered = self.frames_lost = 0
        self.trace: Callable[[float, int, can.Message], None] | None = None  # (t, sender, frame)

    def add(self, core: Core, period: float, phase: float = 0.0) -> int:
        """Add a core ticked every `period` s from `phase`; returns its index."""
        self._nodes.append(_Node(core, period, phase, after_tick=getattr(core, "after_tick", None)))
        idx = len(self._nodes) - 1
        self._push(phase, idx, None)
        return idx

    def _push(self, t: float, idx: int, frame: can.Message | None) -> None:
        heapq.heappush(self._queue, (t, self._seq, idx, frame))
        self._seq += 1

    def send(self, sender: int, frames: list[can.Message], t: float) -> None:
        """Put frames on the simulated bus as if core `sender` had returned them at time t."""
        link = self.link
        for f in frames:
            if self.trace is not None:
                self.trace(t, sender, f)
            for idx in range(len(self._nodes)):
                if idx == sender:
                    continue
                if link.loss and self._rng.random() < link.loss:
                    self.frames_lost += 1
                    continue
                due = t + link.latency
                if link.jitter:
                    due = max(due + self._rng.uniform(0.0, link.jitter), self._last_due.get((sender, idx), 0.0))
                    self._last_due[sender, idx] = due
                self._push(due, idx, f)

    def run_until(self, t_end: float, on_tick: Callable[[int, float], None] | None = None) -> None:
        """Process events up to t_end. on_tick(node index, t) is called before each tick."""
        q = self._queue
        while q and q[0][0] <= t_end + 1e-12:
            t, _, idx, frame = heapq.heappop(q)
            self.t = t
            node = self._nodes[idx]
            if frame is None and on_tick is not None:
                on_tick(idx, t)
            try:
                out = node.core.on_tick(t) if frame is None else node.core.on_frame(frame, t)
            except Exception as exc:
                blame(exc, node.core)
                raise
            if frame is None:
                node.ticks += 1
                self._push(node.phase + node.ticks * node.period, idx, None)
            else:
                self.frames_delivered += 1
            if out:
                self.send(idx, out, t)
            if frame is None and node.after_tick is not None:  # the tick's frames are out
                try:
                    node.after_tick()
                except Exception as exc:
                    blame(exc, node.core)
                    raise
        self.t = t_end
