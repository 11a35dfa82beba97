"""The one rule for an 8-bit alive counter (FEEDBACK, LOAD_FEEDBACK, COMMAND): which frames are
new, how many were lost between them, and whether two senders share one node. Sans-I/O.

A sender adds one (mod 256) with every frame of a message. A receiver compares a frame's counter
with the last one it took:

- one ahead: the next frame;
- 2 to 127 ahead: a gap, and step − 1 frames were lost;
- equal (a duplicate, a hung sender) or behind (a frame overtaken by a newer one): stale. It
  carries nothing new and is dropped; nothing counts as lost.

Stale frames whose counters themselves advance one by one form a second sequence. If the
sequence taken goes on meanwhile, two senders answer for one node (a second drive with the same
ID, a replayed capture): `two_sources` latches and the receiver must stop trusting the node. If
the taken sequence fell silent instead, the sender restarted with a new count: the second
sequence is taken from then on (`restarts`).
"""

from __future__ import annotations

MODULO = 256
HALF = MODULO // 2
SECOND_SEQUENCE_RUN = 3  # stale frames in a row, each one ahead of the last, that make a second sequence


class AliveCounter:
    """Classifies each frame's counter; `take(alive)` says whether to use the frame."""

    __slots__ = ("last", "step", "frames", "lost", "gaps", "stale", "restarts", "two_sources",
                 "_ghost", "_ghost_run", "_taken_during_ghost")

    def __init__(self) -> None:
        self.last: int | None = None  # the counter of the last frame taken
        self.step = 1  # how far the last taken frame advanced the counter (1: none lost before it)
        self.frames = 0  # frames taken
        self.lost = 0  # frames missing between those taken
        self.gaps = 0  # times one or more frames were missing
        self.stale = 0  # frames dropped: duplicates, overtaken frames, a hung sender
        self.restarts = 0  # times the sender started a new count
        self.two_sources = False  # latched: two interleaved sequences on one node
        self._ghost: int | None = None  # last counter of the run of stale frames
        self._ghost_run = 0
        self._taken_during_ghost = 0

    def take(self, alive: int) -> bool:
        """True if the frame with this counter is new (use it); False if stale (drop it)."""
        last = self.last
        if last is None:
            self.last, self.step, self.frames = alive, 1, self.frames + 1
            return True
        step = (alive - last) % MODULO
        if 0 < step < HALF:
            if step != 1:
                self.gaps += 1
                self.lost += step - 1
            self.last, self.step = alive, step
            self.frames += 1
            if self._ghost_run:
                self._taken_during_ghost += 1
            return True
        self.stale += 1
        if step:  # behind, not a duplicate: does it continue a second sequence?
            ghost = self._ghost
            if ghost is not None and (alive - ghost) % MODULO == 1:
                self._ghost_run += 1
            else:
                self._ghost_run, self._taken_during_ghost = 1, 0
            self._ghost = alive
            if self._ghost_run >= SECOND_SEQUENCE_RUN:
                if self._taken_during_ghost:
                    self.two_sources = True
                else:  # the old count stopped and a new one runs: the sender restarted
                    self.restarts += 1
                    self.last, self.step = alive, 1
                    self.frames += 1
                    self._ghost, self._ghost_run = None, 0
                    return True
        return False
