"""Our own frames, remembered for a while, so that a transport's echo of them (udp_multicast
loops every frame back to its sender) is not taken for another node's. Sans-I/O.

Frames are known by ID and payload. The frames a master sends carry a counter (SYNC's, the
COMMAND's alive counter), so within a window shorter than the counters' period each is unique.
"""

from __future__ import annotations

import can


class OwnFrames:
    def __init__(self, ids: frozenset[int], window: int):
        self.ids = ids  # the IDs remembered (others pass untouched)
        self.window = window  # how many frames are remembered, the oldest forgotten first
        self._sent: dict[tuple[int, bytes], None] = {}  # in the order sent

    def remember(self, frames: list[can.Message]) -> list[can.Message]:
        """Note the frames going out; returns them."""
        sent = self._sent
        for f in frames:
            if f.arbitration_id in self.ids:
                sent[(f.arbitration_id, bytes(f.data))] = None
        while len(sent) > self.window:
            del sent[next(iter(sent))]
        return frames

    def is_echo(self, frame: can.Message) -> bool:
        """True (once) for a frame we sent and have not yet seen come back."""
        key = (frame.arbitration_id, bytes(frame.data))
        if key not in self._sent:
            return False
        del self._sent[key]
        return True
