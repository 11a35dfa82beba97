"""A recorded session as per-axis time series, for `lashgate plot`. Sans-I/O: frames in.

Every frame is decoded with the protocol's codec (so with the DBC). Per axis: the drive's
motor position and speed, the load position where there is a load encoder, the commanded
torque and Enable, and the EMCY times. Positions are unwrapped and the load's is referred to
the motor's at the first pair, so motor − load shows the gap and the twist. A gap crossing is
motor − load moving from one flank to the other: past a quarter of the play beyond the middle
of its range, on the other side (with a load encoder); without one, a sign change of the
commanded torque beyond 5 % of the rated torque, which is what makes the gear cross.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from gateway.axis import Unwrapper
from gateway.config import MachineConfig
from gateway.protocol import DecodeError, DriveFeedback, Emergency, LoadFeedback, TorqueCommand
from gateway.fieldbus.codec import codec_for


@dataclass
class AxisSeries:
    name: str
    node: int
    rated_torque: float
    play: float  # rad, the configured total play
    feedback_t: list = field(default_factory=list)
    motor: list = field(default_factory=list)  # rad, at the output
    speed: list = field(default_factory=list)  # rad/s
    load_t: list = field(default_factory=list)
    load: list = field(default_factory=list)  # rad
    command_t: list = field(default_factory=list)
    torque: list = field(default_factory=list)  # N·m
    enable: list = field(default_factory=list)
    emcy_t: list = field(default_factory=list)

    def arrays(self, name: str) -> np.ndarray:
        return np.asarray(getattr(self, name), dtype=float)

    def gap(self) -> tuple[np.ndarray, np.ndarray]:
        """(t, motor − load) at the load samples, both unwrapped, zeroed at the first pair."""
        if not self.load_t or not self.feedback_t:
            return np.empty(0), np.empty(0)
        motor_at = np.interp(self.arrays("load_t"), self.arrays("feedback_t"), self.arrays("motor"))
        d = motor_at - self.arrays("load")
        return self.arrays("load_t"), d - d[0]

    def crossings(self) -> np.ndarray:
        """Times the gear crossed its play (see the module's docstring)."""
        t, d = self.gap()
        if len(d) and self.play > 0.0:
            middle, band = 0.5 * (d.max() + d.min()), 0.25 * self.play
            return _sign_changes(t, d - middle, band, np.ones(len(d), dtype=bool))
        return _sign_changes(self.arrays("command_t"), self.arrays("torque"), 0.05 * self.rated_torque,
                             np.asarray(self.enable, dtype=bool))

    def summary(self) -> dict:
        tq = self.arrays("torque")
        _, gap = self.gap()
        return {"node": self.node, "feedback": len(self.feedback_t), "load_feedback": len(self.load_t),
                "commands": len(self.command_t), "gap_crossings": int(len(self.crossings())),
                "torque_rms": float(np.sqrt(np.mean(tq ** 2))) if len(tq) else None,
                "torque_peak": float(np.max(np.abs(tq))) if len(tq) else None,
                "motor_minus_load_span": float(np.ptp(gap)) if len(gap) else None,
                "emergencies": len(self.emcy_t)}


def _sign_changes(t, x, band: float, valid) -> np.ndarray:
    """Times x went from beyond +band to beyond −band or back (where valid)."""
    out, side = [], 0
    for ti, xi, ok in zip(t, x, valid):
        if not ok:
            side = 0
            continue
        s = 1 if xi > band else -1 if xi < -band else 0
        if s and side and s != side:
            out.append(ti)
        if s:
            side = s
    return np.asarray(out)


class SessionTrace:
    def __init__(self, cfg: MachineConfig):
        self.codec = codec_for(cfg)
        self.axes = {ax.node: AxisSeries(name, ax.node, ax.drive.rated_torque, ax.plant.shaft.backlash) for name, ax in cfg.axes.items()}
        self._unwrap = {n: (Unwrapper(self.codec.position_span(n)), Unwrapper(self.codec.load_position_span(n)))
                        for n in self.axes}
        self.t0: float | None = None
        self.frames = self.foreign = self.bad = 0

    def add(self, frame) -> None:
        self.frames += 1
        if self.t0 is None:
            self.t0 = frame.timestamp
        t = frame.timestamp - self.t0
        try:
            msg = self.codec.decode(frame)
        except DecodeError:
            self.bad += 1
            return
        a = self.axes.get(getattr(msg, "node", None))
        if msg is None or a is None:
            self.foreign += msg is None
            return
        if isinstance(msg, DriveFeedback):
            a.feedback_t.append(t)
            a.motor.append(self._unwrap[a.node][0](msg.position))
            a.speed.append(msg.velocity)
        elif isinstance(msg, LoadFeedback):
            a.load_t.append(t)
            a.load.append(self._unwrap[a.node][1](msg.position))
        elif isinstance(msg, TorqueCommand):
            a.command_t.append(t)
            a.torque.append(msg.torque)
            a.enable.append(msg.enable)
        elif isinstance(msg, Emergency) and msg.error_code:
            a.emcy_t.append(t)

    @property
    def duration(self) -> float:
        ends = [s[-1] for a in self.axes.values() for s in (a.feedback_t, a.command_t) if s]
        return max(ends, default=0.0)

    def summary(self) -> dict:
        return {"frames": self.frames, "duration_s": self.duration, "bad_frames": self.bad,
                "foreign_frames": self.foreign, "axes": {a.name: a.summary() for a in self.axes.values()}}
