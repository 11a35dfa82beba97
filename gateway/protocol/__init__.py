"""The lashgate CAN protocol: typed messages in SI units and the codec built from the DBC."""

from gateway.protocol.codec import Codec, CodecError, NodeScaling, signal_range
from gateway.protocol.messages import (
    AxisSetpoint,
    DriveFeedback,
    DriveState,
    Emergency,
    ErrorCode,
    GatewayHeartbeat,
    GatewayState,
    Heartbeat,
    LoadFeedback,
    Message,
    NmtState,
    Sync,
    TorqueCommand,
)

__all__ = [
    "AxisSetpoint",
    "Codec", "CodecError", "NodeScaling", "signal_range", "DriveFeedback", "DriveState", "Emergency", "ErrorCode",
    "GatewayHeartbeat", "GatewayState", "Heartbeat", "LoadFeedback", "Message", "NmtState", "Sync",
    "TorqueCommand",
]
