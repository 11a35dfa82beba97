"""CAN protocols: one description per protocol (its message classes, gateway.protocol.model),
the codec compiled from it, and the wire rules every core shares (alive counters, own-frame
memory, frame lengths). Imports nothing else of the project."""

from gateway.protocol.codec import Codec
from gateway.protocol.model import DecodeError, EncodeError, NodeScaling, Protocol, ProtocolError
from gateway.protocol.native import (
    NATIVE,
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
    "NATIVE", "AxisSetpoint", "Codec", "DecodeError", "DriveFeedback", "DriveState", "Emergency", "EncodeError",
    "ErrorCode", "GatewayHeartbeat", "GatewayState", "Heartbeat", "LoadFeedback", "Message", "NmtState",
    "NodeScaling", "Protocol", "ProtocolError", "Sync", "TorqueCommand",
]
