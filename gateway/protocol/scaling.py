"""The Codec of a configured machine: each axis' node with its encoder, gear and torque scaling."""

from __future__ import annotations

from gateway.config import MachineConfig
from gateway.protocol.codec import Codec, NodeScaling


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
    return Codec(node_scalings(cfg))
