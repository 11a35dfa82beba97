"""The Codec of a configured machine: each axis' node with its encoder, gear and torque scaling."""

from __future__ import annotations

from gateway.config import MachineConfig
from gateway.protocol import Codec, NodeScaling
from gateway.protocol.profiles import profile


def node_scalings(cfg: MachineConfig) -> dict[int, NodeScaling]:
    return {
        ax.node: NodeScaling(
            motor_counts_per_rev=ax.encoder.motor_counts_per_rev,
            gear_ratio=ax.drive.gear_ratio,
            rated_torque=ax.drive.rated_torque,
            load_counts_per_rev=ax.encoder.load_counts_per_rev,
        )
        for ax in cfg.axes.values()
    }


def codec_for(cfg: MachineConfig) -> Codec:
    """The codec of the machine's drives; every axis speaks one profile (the config check says so)."""
    names = {ax.drive.profile for ax in cfg.axes.values()}
    if len(names) != 1:
        raise ValueError(f"the axes speak several drive profiles ({', '.join(sorted(names))}); "
                         "a machine's cyclic path runs one")
    return Codec(node_scalings(cfg), profile(names.pop()).protocol)
