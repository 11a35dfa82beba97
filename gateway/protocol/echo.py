"""Our own frames, remembered for a while, so that a transport's echo of them (udp_multicast
loops every frame back to its sender) is not taken for another node's. Sans-I/O.

Frames are known by ID and payload. Some repeat exactly (a CiA 402 RPDO has no counter: a drive
held disabled gets the same controlword and zero torque every cycle), and a transport that is
late by a cycle echoes two copies after both went out: each copy sent is remembered, and each
echo takes back the oldest copy of its frame. A copy is forgotten once `window` frames have
been sent after it.
"""

from __future__ import annotations

from collections import deque

import can


class OwnFrames:
    def __init__(self, ids: frozenset[int], window: int):
        self.ids = ids  # the IDs remembered (others pass untouched)
        self.window = window  # how many frames are remembered, the oldest forgotten first
        self._sent = 0  # frames remembered so far: the last one's number
        self._order: deque[tuple[int, tuple[int, bytes]]] = deque()  # (number, frame) in the order sent
        self._pending: dict[tuple[int, bytes], deque[int]] = {}  # frame -> numbers of its copies not yet echoed

    def remember(self, frames: list[can.Message]) -> list[can.Message]:
        """Note the frames going out; returns them."""
        order, pending, ids = self._order, self._pending, self.ids
        sent = self._sent
        for f in frames:
            if f.arbitration_id in ids:
                sent += 1
                key = (f.arbitration_id, bytes(f.data))
                order.append((sent, key))
                copies = pending.get(key)
                if copies is None:
                    pending[key] = copies = deque()
                copies.append(sent)
        self._sent = sent
        oldest = sent - self.window
        while order and order[0][0] <= oldest:
            number, key = order.popleft()
            copies = pending.get(key)
            if copies and copies[0] == number:  # not echoed yet: forgotten
                copies.popleft()
                if not copies:
                    del pending[key]
        return frames

    def is_echo(self, frame: can.Message) -> bool:
        """True for a frame we sent of which a copy has not come back yet (it takes that copy back)."""
        key = (frame.arbitration_id, bytes(frame.data))
        copies = self._pending.get(key)
        if not copies:
            return False
        copies.popleft()
        if not copies:
            del self._pending[key]
        return True
