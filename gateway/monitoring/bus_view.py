"""What a bus shows, per axis, from the frames seen on it. Sans-I/O: frames and times in.

Every frame is decoded with the protocol's codec (so with the DBC): drive feedback (position,
speed, state, alive-counter gaps), load feedback, the gateway's commands (torque, enable),
EMCY and heartbeats; frames outside the protocol and malformed ones are counted. Rates and the
measured bus load come from the frames' bits (linux/can/length.h, typical stuffing).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import can

from gateway.config import MachineConfig
from gateway.protocol import AxisSetpoint, DecodeError, DriveFeedback, Emergency, Heartbeat, LoadFeedback, TorqueCommand
from gateway.protocol.alive import AliveCounter
from gateway.protocol.frames import frame_bits
from gateway.fieldbus.codec import codec_for


@dataclass
class AxisView:
    node: int
    position: float | None = None  # rad, motor side at the output
    speed: float | None = None  # rad/s
    load_position: float | None = None
    state: str = "-"
    torque: float | None = None  # N·m commanded
    enable: bool | None = None
    feedback: int = 0
    commands: int = 0
    emergencies: int = 0
    last_emcy: int | None = None
    alive: AliveCounter = field(default_factory=AliveCounter, repr=False)  # FEEDBACK's counter

    @property
    def alive_gaps(self) -> int:
        return self.alive.gaps


class BusView:
    def __init__(self, cfg: MachineConfig):
        self.cfg = cfg
        self.codec = codec_for(cfg)
        self.axes = {name: AxisView(ax.node) for name, ax in cfg.axes.items()}
        self._by_node = {ax.node: name for name, ax in cfg.axes.items()}
        self.frames = 0
        self.bits = 0
        self.foreign = 0
        self.bad = 0
        self.kinds: Counter[str] = Counter()
        self.first_t: float | None = None
        self.last_t: float | None = None

    def on_frame(self, frame: can.Message, t: float) -> None:
        self.frames += 1
        self.bits += frame_bits(len(frame.data), worst=False)
        self.first_t = t if self.first_t is None else self.first_t
        self.last_t = t
        if frame.is_error_frame:
            self.kinds["error frame"] += 1
            return
        try:
            msg = self.codec.decode(frame)
        except DecodeError:
            self.bad += 1
            return
        if msg is None:
            self.foreign += 1
            return
        self.kinds[type(msg).__name__] += 1
        a = self.axes.get(self._by_node.get(getattr(msg, "node", 0), ""))
        if a is None:
            return
        if isinstance(msg, DriveFeedback):
            a.alive.take(msg.alive)
            a.position, a.speed, a.state = msg.position, msg.velocity, msg.state.name.lower()
            a.feedback += 1
        elif isinstance(msg, LoadFeedback):
            a.load_position = msg.position
        elif isinstance(msg, TorqueCommand):
            a.torque, a.enable = msg.torque, msg.enable
            a.commands += 1
        elif isinstance(msg, Emergency):
            a.emergencies += 1
            a.last_emcy = msg.error_code
        elif isinstance(msg, (Heartbeat, AxisSetpoint)):
            pass

    @property
    def span(self) -> float:
        return 0.0 if self.first_t is None else self.last_t - self.first_t

    def rate(self, count: int) -> float:
        return count / self.span if self.span > 0 else 0.0

    @property
    def load(self) -> float:
        """Measured bus load (typical stuffing) over the span seen."""
        return self.bits / self.span / self.cfg.bus.bitrate if self.span > 0 else 0.0

    def snapshot(self) -> dict:
        return {
            "frames": self.frames, "span_s": self.span, "frame_rate": self.rate(self.frames), "bus_load": self.load,
            "foreign": self.foreign, "bad": self.bad, "kinds": dict(self.kinds),
            "axes": {n: {"node": a.node, "state": a.state, "position": a.position, "speed": a.speed,
                         "load_position": a.load_position, "torque": a.torque, "enable": a.enable,
                         "feedback_rate": self.rate(a.feedback), "command_rate": self.rate(a.commands),
                         "alive_gaps": a.alive_gaps, "emergencies": a.emergencies, "last_emcy": a.last_emcy}
                     for n, a in self.axes.items()},
        }
