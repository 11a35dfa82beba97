"""Bus load of a configuration: bits a cycle, worst case and typical, and the rate that fits."""

from __future__ import annotations

from dataclasses import dataclass

from gateway.config import MachineConfig
from gateway.protocol.frames import frame_bits
from gateway.protocol.profiles import profile


def message_lengths(cfg: MachineConfig) -> dict[str, int]:
    """Payload length of each message kind of the machine's drive profile."""
    names = {ax.drive.profile for ax in cfg.axes.values()} or {"native"}
    return {m.name: m.length for name in sorted(names) for m in profile(name).protocol.messages}


@dataclass(frozen=True)
class BusLoad:
    bits_per_cycle_worst: int
    bits_per_cycle_typical: int
    frames_per_cycle: int
    cycle_hz: float
    bitrate: int
    heartbeat_bits_per_s: float

    @property
    def worst(self) -> float:
        return (self.bits_per_cycle_worst * self.cycle_hz + self.heartbeat_bits_per_s) / self.bitrate

    @property
    def typical(self) -> float:
        return (self.bits_per_cycle_typical * self.cycle_hz + self.heartbeat_bits_per_s) / self.bitrate

    def max_rate(self, limit: float) -> float:
        """The largest cycle rate (Hz) whose worst-case load stays within `limit`."""
        return max(0.0, (limit * self.bitrate - self.heartbeat_bits_per_s) / self.bits_per_cycle_worst)


def cycle_frames(cfg: MachineConfig) -> list[tuple[str, int, str]]:
    """The frames of one cycle: (message kind, node, axis name); SYNC has node 0 and no axis."""
    synchronous = any(profile(ax.drive.profile).synchronous for ax in cfg.axes.values())
    frames = [("SYNC", 0, "")] if synchronous else []
    for name, ax in cfg.axes.items():
        p = profile(ax.drive.profile)
        frames.append((p.command, ax.node, name))
        if p.synchronous:  # feedback at the drive's own rate is counted beside the cycle (bus_load)
            frames += [(kind, ax.node, name) for kind in p.feedback
                       if kind != p.load_feedback or ax.encoder.has_load_encoder]
    return frames


def bus_load(cfg: MachineConfig) -> BusLoad:
    dlc = message_lengths(cfg)
    kinds = [kind for kind, _, _ in cycle_frames(cfg)]
    worst = sum(frame_bits(dlc[k], True) for k in kinds)
    typical = sum(frame_bits(dlc[k], False) for k in kinds)
    hb = (frame_bits(dlc["GATEWAY_HEARTBEAT"]) / cfg.heartbeat_period if "GATEWAY_HEARTBEAT" in dlc else 0.0) + sum(
        frame_bits(dlc["HEARTBEAT"]) / ax.drive.heartbeat_period for ax in cfg.axes.values())
    for ax in cfg.axes.values():  # feedback a drive sends at its own rate
        p = profile(ax.drive.profile)
        if not p.synchronous:
            rate = ax.drive.feedback_rate or cfg.cycle_hz
            hb += sum(frame_bits(dlc[kind]) for kind in p.feedback) * rate
        hb += sum(frame_bits(dlc[kind]) * getattr(ax.drive, rate) for kind, rate in p.reports)
    if cfg.input.source == "can":  # the motion software's SETPOINT frames, at their own rate
        hb += len(cfg.axes) * frame_bits(dlc["SETPOINT"]) * cfg.input.can_rate
    return BusLoad(worst, typical, len(kinds), cfg.cycle_hz, cfg.bus.bitrate, hb)


def over_budget(cfg: MachineConfig, load: BusLoad | None = None) -> str | None:
    """Why the machine does not fit its bus (the worst case over bus.load_limit), with what would
    make it fit; None when it fits. A gateway drives one bus: every axis' frames share it."""
    if load is None:
        load = bus_load(cfg)
    limit = cfg.bus.load_limit
    if load.worst <= limit:
        return None
    return (f"{len(cfg.axes)} axes at {cfg.cycle_hz:g} Hz need {load.worst * 100:.1f} % of the "
            f"{cfg.bus.bitrate / 1e6:g} Mbit/s bus (worst-case stuffing), over bus.load_limit {limit * 100:.0f} %: "
            f"lower cycle_hz to {load.max_rate(limit):.0f} Hz or less (a gateway drives one bus, which all its "
            "axes share)")
