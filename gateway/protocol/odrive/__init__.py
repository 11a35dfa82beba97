"""The ODrive CANSimple profile: its frames (firmware 0.6.x)."""

from gateway.protocol.odrive.messages import (
    ODRIVE, SUPPORTED_FIRMWARE, AxisState, ClearErrors, ControlMode, EncoderEstimates, Estop, InputMode,
    OdriveHeartbeat, SetAxisState, SetControllerMode, SetInputTorque, Torques, Version, VersionRequest,
    error_words,
)

__all__ = ["ODRIVE", "SUPPORTED_FIRMWARE", "AxisState", "ClearErrors", "ControlMode", "EncoderEstimates", "Estop",
           "InputMode", "OdriveHeartbeat", "SetAxisState", "SetControllerMode", "SetInputTorque", "Torques", "Version",
           "VersionRequest", "error_words"]
