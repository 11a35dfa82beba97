"""A core's port to the bus: decodes what comes in and encodes what goes out, counting both."""

from __future__ import annotations

from typing import Sequence

import can

from gateway.protocol.codec import Codec
from gateway.protocol.echo import OwnFrames
from gateway.protocol.model import DecodeError
from gateway.protocol.native import Message


class Port:
    def __init__(self, codec: Codec, own: OwnFrames | None = None):
        """own: the frames this core sends that a transport may loop back to it (udp_multicast does);
        their echoes are counted in and dropped before decoding."""
        self.codec = codec
        self.own = own
        self.frames_in = self.frames_out = 0
        self.echoes = 0  # our own frames, come back
        self.bad_frames = 0  # protocol IDs with the wrong length, flags or values
        self.foreign_frames = 0  # IDs outside the protocol or for unconfigured nodes

    def receive(self, frame: can.Message) -> Message | None:
        """The frame's message, or None (counted) when it is not one this core can use."""
        self.frames_in += 1
        own = self.own
        if own is not None and frame.arbitration_id in own.ids and own.is_echo(frame):
            self.echoes += 1
            return None
        try:
            msg = self.codec.decode(frame)
        except DecodeError:
            self.bad_frames += 1
            return None
        if msg is None:
            self.foreign_frames += 1
        return msg

    def send(self, msgs: Sequence[Message], t: float) -> list[can.Message]:
        frames = [self.codec.encode(m, t) for m in msgs]
        self.frames_out += len(frames)
        if self.own is not None:
            self.own.remember(frames)
        return frames
