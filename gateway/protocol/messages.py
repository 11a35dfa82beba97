"""Typed protocol messages. SI units, referred to the gearbox output; no bit layouts here.

Treat them as values: nothing changes a message once made. They are not frozen dataclasses
because a frozen one costs 3.6 µs to build against 0.8 µs, on a path that runs for every frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import Union


class DriveState(IntEnum):
    DISABLED = 0
    ENABLED = 1
    FAULT = 2


class NmtState(IntEnum):
    BOOT_UP = 0
    STOPPED = 4
    OPERATIONAL = 5
    PRE_OPERATIONAL = 127


class GatewayState(IntEnum):
    STARTING = 0
    RUNNING = 1
    FAULT = 2
    STOPPING = 3


class ErrorCode(IntEnum):
    """CiA 301 emergency error codes the drives use."""

    NO_ERROR = 0x0000
    OVER_CURRENT = 0x2310
    DEVICE_HARDWARE = 0x5000
    INTERNAL_SOFTWARE = 0x6100
    ENCODER_FAULT = 0x7305
    COMMAND_TIMEOUT = 0x8130
    FOLLOWING_ERROR = 0x8611


@dataclass(slots=True)
class Sync:
    counter: int


@dataclass(slots=True)
class DriveFeedback:
    node: int
    position: float  # rad, motor encoder referred to the gearbox output (wraps, see Codec.position_span)
    velocity: float  # rad/s, motor speed referred to the gearbox output
    state: DriveState
    torque_saturated: bool
    watchdog_tripped: bool
    alive: int


@dataclass(slots=True)
class LoadFeedback:
    node: int
    position: float  # rad, load encoder at the gearbox output (wraps, see Codec.load_position_span)
    alive: int


@dataclass(slots=True)
class TorqueCommand:
    node: int
    torque: float  # N·m at the gearbox output
    enable: bool
    fault_reset: bool
    alive: int


@dataclass(slots=True)
class Emergency:
    node: int
    error_code: int  # an ErrorCode value, or an unknown code passed through
    error_register: int


@dataclass(slots=True)
class Heartbeat:
    node: int
    state: NmtState


@dataclass(slots=True)
class GatewayHeartbeat:
    nmt_state: NmtState
    state: GatewayState


@dataclass(slots=True)
class AxisSetpoint:
    """A motion setpoint for the axis on this node, from the motion software over CAN."""

    node: int
    position: float  # rad, load side, from the axis' zero
    counter: int


Message = Union[Sync, DriveFeedback, LoadFeedback, TorqueCommand, Emergency, Heartbeat, GatewayHeartbeat,
                AxisSetpoint]
