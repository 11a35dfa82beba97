"""The CiA 402 drive profile (CANopen): its cyclic frames and its state machine."""

from gateway.protocol.cia402.messages import (
    CIA402, SYNC_OVERFLOW, CanopenSync, Cia402Command, Cia402Motion, Cia402Status, MasterHeartbeat, NmtCommand,
    NmtControl, SdoRequest, SdoResponse,
)

__all__ = ["CIA402", "SYNC_OVERFLOW", "CanopenSync", "Cia402Command", "Cia402Motion", "Cia402Status",
           "MasterHeartbeat", "NmtCommand", "NmtControl", "SdoRequest", "SdoResponse"]
