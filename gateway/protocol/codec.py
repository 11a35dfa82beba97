"""Codec: CAN frames to typed messages in SI units and back, built from dbc/lashgate.dbc.

This is the only module that knows frame IDs, bit layouts and wire scalings. cantools reads the
DBC; the bits are packed by layouts compiled from it (gateway.protocol.layout, bit-identical to
cantools and faster than its generic path); this module adds the per-node physical scaling (encoder counts per
revolution, gear ratio, rated torque) that the DBC cannot hold, and refers every quantity to the
gearbox output.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property, lru_cache
from pathlib import Path
from typing import Callable, Mapping

import can
import cantools

from gateway.protocol.layout import BitLayout, LayoutError
from gateway.protocol.messages import (
    AxisSetpoint,
    DriveFeedback,
    DriveState,
    Emergency,
    GatewayHeartbeat,
    GatewayState,
    Heartbeat,
    LoadFeedback,
    Message,
    NmtState,
    Sync,
    TorqueCommand,
)
from gateway.resources import dbc_path

_TWO_PI = 2.0 * math.pi
_INT32_SPAN = 1 << 32


class CodecError(ValueError):
    """A frame that does not fit the protocol, or a message that cannot be put on the wire."""


@dataclass(frozen=True)
class NodeScaling:
    """Physical scaling of one drive node. Torques and positions refer to the gearbox output."""

    motor_counts_per_rev: int  # encoder counts per motor revolution
    gear_ratio: float  # motor revolutions per output revolution
    rated_torque: float  # N·m at the output; TargetTorque is in per mille of it
    load_counts_per_rev: int = 0  # load encoder counts per output revolution (0: none)

    @cached_property
    def motor_rad_per_count(self) -> float:
        return _TWO_PI / (self.motor_counts_per_rev * self.gear_ratio)

    @cached_property
    def load_rad_per_count(self) -> float:
        return _TWO_PI / self.load_counts_per_rev if self.load_counts_per_rev else 0.0


@lru_cache(maxsize=None)
def signal_range(kind: str, signal: str) -> tuple[float, float]:
    """(minimum, maximum) of a signal in its DBC unit, e.g. ("COMMAND", "TargetTorque") in per mille.
    For the code outside this module that must keep values inside the wire's range."""
    db = cantools.database.load_file(str(dbc_path()))
    name = kind if kind in ("SYNC", "GATEWAY_HEARTBEAT") else f"{kind}_1"
    sig = db.get_message_by_name(name).get_signal_by_name(signal)
    return float(sig.minimum), float(sig.maximum)


def _on_step(value: float, step: float) -> float:
    """The value on the signal's grid, so that cantools' range check sees what will be sent."""
    return round(value / step) * step


def _wrap_int32(counts: int) -> int:
    return (counts + (1 << 31)) % _INT32_SPAN - (1 << 31)


_DRIVE_STATES = tuple(DriveState(v) for v in range(3))

# the signals of each kind, in the order the DBC lists them (checked when a Codec is made: the
# per-frame code packs and unpacks by position)
SIGNALS = {
    "SYNC": ("SyncCounter",),
    "GATEWAY_HEARTBEAT": ("NmtState", "GatewayState"),
    "FEEDBACK": ("MotorPosition", "MotorVelocity", "DriveState", "TorqueSaturated", "WatchdogTripped", "AliveCounter"),
    "LOAD_FEEDBACK": ("LoadPosition", "AliveCounter"),
    "COMMAND": ("TargetTorque", "Enable", "FaultReset", "AliveCounter"),
    "EMCY": ("ErrorCode", "ErrorRegister"),
    "HEARTBEAT": ("NmtState",),
    "SETPOINT": ("TargetPosition", "SetpointCounter"),
}


class Codec:
    """Encode and decode lashgate frames for the configured nodes."""

    def __init__(self, scalings: Mapping[int, NodeScaling], dbc: str | Path | None = None):
        self.db = cantools.database.load_file(str(dbc or dbc_path()))
        self.scalings = dict(scalings)
        node1 = self.db.get_message_by_name("COMMAND_1"), self.db.get_message_by_name("FEEDBACK_1")
        self._torque_step = node1[0].get_signal_by_name("TargetTorque").scale  # per mille
        self._velocity_step = node1[1].get_signal_by_name("MotorVelocity").scale  # rad/s at the motor
        self._by_id: dict[int, tuple[str, int, object]] = {}
        self._by_kind: dict[tuple[str, int], object] = {}
        for m in self.db.messages:
            kind, _, suffix = m.name.rpartition("_")
            if suffix.isdigit():
                node = int(suffix)
            else:
                kind, node = m.name, 0
            layout = BitLayout(m)
            if SIGNALS.get(kind) != layout.names:
                raise CodecError(f"{m.name}: signals {layout.names}, expected {SIGNALS.get(kind)} in this order")
            self._by_id[m.frame_id] = (kind, node, layout)
            self._by_kind[(kind, node)] = layout
        self._decoders: dict[str, Callable[[int, dict], Message]] = {
            "SYNC": self._dec_sync,
            "GATEWAY_HEARTBEAT": self._dec_gateway_heartbeat,
            "FEEDBACK": self._dec_feedback,
            "LOAD_FEEDBACK": self._dec_load_feedback,
            "COMMAND": self._dec_command,
            "EMCY": self._dec_emcy,
            "HEARTBEAT": self._dec_heartbeat,
            "SETPOINT": self._dec_setpoint,
        }

    # ------------------------------------------------------------------ spans
    def position_span(self, node: int) -> float:
        """Output angle (rad) after which the 32-bit motor position wraps."""
        return _INT32_SPAN * self._scaling(node).motor_rad_per_count

    def load_position_span(self, node: int) -> float:
        return _INT32_SPAN * self._scaling(node).load_rad_per_count

    def _scaling(self, node: int) -> NodeScaling:
        try:
            return self.scalings[node]
        except KeyError:
            raise CodecError(f"node {node} is not configured") from None

    def frame_id(self, kind: str, node: int = 0) -> int:
        """The arbitration ID of a message kind for a node (0 for SYNC and the gateway heartbeat)."""
        try:
            return self._by_kind[(kind, node)].frame_id
        except KeyError:
            raise CodecError(f"no {kind} message for node {node}") from None

    def identify(self, frame_id: int) -> tuple[str, int] | None:
        """(message kind, node) of a protocol frame ID, e.g. ("FEEDBACK", 2); None outside the protocol."""
        entry = self._by_id.get(frame_id)
        return None if entry is None else entry[:2]

    # ----------------------------------------------------------------- decode
    def decode(self, frame: can.Message) -> Message | None:
        """The typed message of a frame; None for an ID outside the protocol or an unconfigured node.

        Raises CodecError for a frame with the protocol's ID but the wrong length or flags.
        """
        entry = self._by_id.get(frame.arbitration_id)
        if entry is None or frame.is_extended_id:
            return None
        kind, node, m = entry
        if node and node not in self.scalings:
            return None
        if frame.is_error_frame or frame.is_remote_frame:
            raise CodecError(f"{m.name}: error or remote frame")
        if len(frame.data) != m.length:
            raise CodecError(f"{m.name}: DLC {len(frame.data)}, expected {m.length}")
        return self._decoders[kind](node, m.unpack(frame.data))

    # the decoders take the signals in the DBC's order, checked against SIGNALS at start
    def _dec_sync(self, node: int, v: tuple) -> Sync:
        return Sync(int(v[0]))

    def _dec_gateway_heartbeat(self, node: int, v: tuple) -> GatewayHeartbeat:
        try:
            return GatewayHeartbeat(NmtState(int(v[0])), GatewayState(int(v[1])))
        except ValueError as exc:
            raise CodecError(f"GATEWAY_HEARTBEAT: {exc}") from None

    def _dec_feedback(self, node: int, v: tuple) -> DriveFeedback:
        s = self.scalings[node]
        position, velocity, raw_state, saturated, tripped, alive = v
        if raw_state > 2:
            raise CodecError(f"FEEDBACK_{node}: reserved DriveState {raw_state}")
        return DriveFeedback(node, position * s.motor_rad_per_count, velocity / s.gear_ratio,
                             _DRIVE_STATES[raw_state], saturated == 1, tripped == 1, alive)

    def _dec_load_feedback(self, node: int, v: tuple) -> LoadFeedback:
        s = self.scalings[node]
        if not s.load_counts_per_rev:
            raise CodecError(f"LOAD_FEEDBACK_{node}: node {node} has no load encoder configured")
        return LoadFeedback(node, v[0] * s.load_rad_per_count, v[1])

    def _dec_command(self, node: int, v: tuple) -> TorqueCommand:
        torque, enable, reset, alive = v
        return TorqueCommand(node, torque * 1e-3 * self.scalings[node].rated_torque, enable == 1, reset == 1, alive)

    def _dec_emcy(self, node: int, v: tuple) -> Emergency:
        return Emergency(node, int(v[0]), int(v[1]))

    def _dec_heartbeat(self, node: int, v: tuple) -> Heartbeat:
        try:
            return Heartbeat(node, NmtState(int(v[0])))
        except ValueError as exc:
            raise CodecError(f"HEARTBEAT_{node}: {exc}") from None

    def _dec_setpoint(self, node: int, v: tuple) -> AxisSetpoint:
        return AxisSetpoint(node, float(v[0]), int(v[1]))

    # ----------------------------------------------------------------- encode
    def encode(self, msg: Message, timestamp: float = 0.0) -> can.Message:
        """The frame of a typed message. Raises CodecError if a value does not fit its signal."""
        # values in the DBC's signal order (SIGNALS)
        cls = type(msg)
        if cls is TorqueCommand:
            s = self._scaling(msg.node)
            kind, node = "COMMAND", msg.node
            values = (_on_step(msg.torque / s.rated_torque * 1e3, self._torque_step), int(msg.enable),
                      int(msg.fault_reset), msg.alive)
        elif cls is DriveFeedback:
            s = self._scaling(msg.node)
            kind, node = "FEEDBACK", msg.node
            values = (_wrap_int32(round(msg.position / s.motor_rad_per_count)),
                      _on_step(msg.velocity * s.gear_ratio, self._velocity_step), int(msg.state),
                      int(msg.torque_saturated), int(msg.watchdog_tripped), msg.alive)
        elif cls is LoadFeedback:
            s = self._scaling(msg.node)
            if not s.load_counts_per_rev:
                raise CodecError(f"node {msg.node} has no load encoder configured")
            kind, node = "LOAD_FEEDBACK", msg.node
            values = (_wrap_int32(round(msg.position / s.load_rad_per_count)), msg.alive)
        elif cls is Sync:
            kind, node, values = "SYNC", 0, (msg.counter,)
        elif cls is GatewayHeartbeat:
            kind, node, values = "GATEWAY_HEARTBEAT", 0, (int(msg.nmt_state), int(msg.state))
        elif cls is Emergency:
            self._scaling(msg.node)
            kind, node, values = "EMCY", msg.node, (msg.error_code, msg.error_register)
        elif cls is Heartbeat:
            self._scaling(msg.node)
            kind, node, values = "HEARTBEAT", msg.node, (int(msg.state),)
        elif cls is AxisSetpoint:
            self._scaling(msg.node)
            kind, node, values = "SETPOINT", msg.node, (_on_step(msg.position, 1e-6), msg.counter)
        else:
            raise CodecError(f"not a lashgate message: {msg!r}")
        m = self._by_kind.get((kind, node))
        if m is None:
            raise CodecError(f"no {kind} message for node {node} in the DBC")
        try:
            data = m.pack(values)
        except (LayoutError, ValueError, KeyError, TypeError) as exc:
            raise CodecError(f"{m.name}: {exc}") from None
        return can.Message(arbitration_id=m.frame_id, data=data, is_extended_id=False,
                           timestamp=timestamp, dlc=m.length)
