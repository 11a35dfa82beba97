"""A core's port to the bus: decodes what comes in and encodes what goes out, counting both."""

from __future__ import annotations

import can

from gateway.protocol.codec import Codec
from gateway.protocol.model import DecodeError
from gateway.protocol.native import Message


class Port:
    def __init__(self, codec: Codec):
        self.codec = codec
        self.frames_in = self.frames_out = 0
        self.bad_frames = 0  # protocol IDs with the wrong length, flags or values
        self.foreign_frames = 0  # IDs outside the protocol or for unconfigured nodes

    def receive(self, frame: can.Message) -> Message | None:
        """The frame's message, or None (counted) when it is not one this core can use."""
        self.frames_in += 1
        try:
            msg = self.codec.decode(frame)
        except DecodeError:
            self.bad_frames += 1
            return None
        if msg is None:
            self.foreign_frames += 1
        return msg

    def send(self, msgs: list[Message], t: float) -> list[can.Message]:
        frames = [self.codec.encode(m, t) for m in msgs]
        self.frames_out += len(frames)
        return frames
