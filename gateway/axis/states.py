"""The axis' state machine, as a table: every transition is one (state, event) entry. Sans-I/O.

DISABLED (commands with Enable=0) → ENABLING (Enable=1, zero torque, until the drive reports
Enabled) → ENABLED (controller output through the limiter) → FAULT (Enable=0, zero torque,
latched until an explicit reset). An event with no entry for the present state changes nothing.
FAULT leaves only by RESET; no event leads from FAULT to an enabled state.
"""

from __future__ import annotations

from enum import Enum


class AxisState(str, Enum):
    DISABLED = "disabled"
    ENABLING = "enabling"
    ENABLED = "enabled"
    FAULT = "fault"


class AxisEvent(Enum):
    ENABLE = "enable"  # the supervisor asks for the axis
    DISABLE = "disable"  # the supervisor lets it go
    DRIVE_ENABLED = "drive enabled"  # the drive reports Enabled while enabling
    START_ENABLED = "start enabled"  # a run that begins in steady state
    FAULT = "fault"  # a watchdog, the drive or the controller failed
    RESET = "reset"  # an explicit fault reset went out


D, G, E, F = AxisState.DISABLED, AxisState.ENABLING, AxisState.ENABLED, AxisState.FAULT

TRANSITIONS: dict[tuple[AxisState, AxisEvent], AxisState] = {
    (D, AxisEvent.ENABLE): G,
    (G, AxisEvent.DISABLE): D,
    (E, AxisEvent.DISABLE): D,
    (G, AxisEvent.DRIVE_ENABLED): E,
    (D, AxisEvent.START_ENABLED): E,
    (G, AxisEvent.START_ENABLED): E,
    (E, AxisEvent.START_ENABLED): E,
    (D, AxisEvent.FAULT): F,
    (G, AxisEvent.FAULT): F,
    (E, AxisEvent.FAULT): F,
    (F, AxisEvent.RESET): D,
    (D, AxisEvent.RESET): D,
}


class AxisStateMachine:
    """The present state, the latched fault reason, and every reason a fault was entered with."""

    def __init__(self, reasons: list[str]):
        self.state = AxisState.DISABLED
        self.fault_reason: str | None = None
        self.reasons = reasons  # every fault's reason, in order (the axis' statistics hold the list)

    def fire(self, event: AxisEvent, reason: str | None = None) -> bool:
        """Take the transition of this event from the present state; False if it has none."""
        new = TRANSITIONS.get((self.state, event))
        if new is None:
            return False
        if event is AxisEvent.FAULT:
            self.fault_reason = reason
            self.reasons.append(reason or "fault")
        elif event is AxisEvent.RESET:
            self.fault_reason = None
        self.state = new
        return True
