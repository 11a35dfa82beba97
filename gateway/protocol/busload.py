"""Bus load of a configuration: bits a cycle, worst case and typical, and the rate that fits.

Frame lengths follow linux/can/length.h for classic CAN with 11-bit IDs: 47 + 8·DLC bits
without stuffing (SOF to EOF plus the 3-bit intermission), plus at most one stuff bit per four
bits of the 34 + 8·DLC bits from SOF to the CRC (worst case: 135 bits for 8 bytes).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cantools

from gateway.config import MachineConfig
from gateway.resources import dbc_path


@lru_cache(maxsize=1)
def message_lengths() -> dict[str, int]:
    """Payload length of each message kind, read from the DBC (node 1 stands for every node)."""
    db = cantools.database.load_file(str(dbc_path()))
    return {m.name.removesuffix("_1"): m.length for m in db.messages}


def frame_bits(dlc: int, worst: bool = True) -> int:
    bits = 47 + 8 * dlc
    stuffable = 34 + 8 * dlc
    return bits + ((stuffable - 1) // 4 if worst else stuffable // 20)  # typical: ~5 % stuffing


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
    frames = [("SYNC", 0, "")]
    for name, ax in cfg.axes.items():
        frames += [("COMMAND", ax.node, name), ("FEEDBACK", ax.node, name)]
        if ax.encoder.load_counts_per_rev:
            frames.append(("LOAD_FEEDBACK", ax.node, name))
    return frames


def bus_load(cfg: MachineConfig) -> BusLoad:
    dlc = message_lengths()
    kinds = [kind for kind, _, _ in cycle_frames(cfg)]
    worst = sum(frame_bits(dlc[k], True) for k in kinds)
    typical = sum(frame_bits(dlc[k], False) for k in kinds)
    hb = frame_bits(dlc["GATEWAY_HEARTBEAT"]) / cfg.heartbeat_period + sum(
        frame_bits(dlc["HEARTBEAT"]) / ax.drive.heartbeat_period for ax in cfg.axes.values())
    if cfg.input.source == "can":  # the motion software's SETPOINT frames, at their own rate
        hb += len(cfg.axes) * frame_bits(dlc["SETPOINT"]) * cfg.input.can_rate
    return BusLoad(worst, typical, len(kinds), cfg.cycle_hz, cfg.bus.bitrate, hb)
