"""The CiA 402 drive state machine ("power drive system"), as one table both sides read.

The gateway decodes a drive's statusword to its state and picks the controlword that walks it
towards what the axis wants (shutdown → switch on → enable operation; a rising edge of bit 7
resets a fault); the emulated drive takes a controlword through the same table. Sans-I/O.
"""

from __future__ import annotations

from enum import Enum


class Cia402State(Enum):
    NOT_READY_TO_SWITCH_ON = "not ready to switch on"
    SWITCH_ON_DISABLED = "switch on disabled"
    READY_TO_SWITCH_ON = "ready to switch on"
    SWITCHED_ON = "switched on"
    OPERATION_ENABLED = "operation enabled"
    QUICK_STOP_ACTIVE = "quick stop active"
    FAULT_REACTION_ACTIVE = "fault reaction active"
    FAULT = "fault"


S = Cia402State

# statusword: (mask, value) of each state (CiA 402 table "state coding"); bits 0-3, 5, 6
STATUSWORD = {
    S.NOT_READY_TO_SWITCH_ON: (0x4F, 0x00),
    S.SWITCH_ON_DISABLED: (0x4F, 0x40),
    S.READY_TO_SWITCH_ON: (0x6F, 0x21),
    S.SWITCHED_ON: (0x6F, 0x23),
    S.OPERATION_ENABLED: (0x6F, 0x27),
    S.QUICK_STOP_ACTIVE: (0x6F, 0x07),
    S.FAULT_REACTION_ACTIVE: (0x4F, 0x0F),
    S.FAULT: (0x4F, 0x08),
}
VOLTAGE_ENABLED = 1 << 4
WARNING = 1 << 7
REMOTE = 1 << 9
INTERNAL_LIMIT = 1 << 11  # the torque is held at a limit


class Command(Enum):
    SHUTDOWN = 0x06
    SWITCH_ON = 0x07
    ENABLE_OPERATION = 0x0F
    DISABLE_VOLTAGE = 0x00
    QUICK_STOP = 0x02
    FAULT_RESET = 0x80


# controlword: (mask, value) of each command; the fault reset is a rising edge of bit 7
CONTROLWORD = {
    Command.SHUTDOWN: (0x87, 0x06),
    Command.SWITCH_ON: (0x8F, 0x07),
    Command.ENABLE_OPERATION: (0x8F, 0x0F),
    Command.DISABLE_VOLTAGE: (0x82, 0x00),
    Command.QUICK_STOP: (0x86, 0x02),
}

# (state, command) -> state, the transitions a controlword drives (CiA 402 numbering in comments)
TRANSITIONS = {
    (S.SWITCH_ON_DISABLED, Command.SHUTDOWN): S.READY_TO_SWITCH_ON,  # 2
    (S.READY_TO_SWITCH_ON, Command.SWITCH_ON): S.SWITCHED_ON,  # 3
    (S.SWITCHED_ON, Command.ENABLE_OPERATION): S.OPERATION_ENABLED,  # 4
    (S.OPERATION_ENABLED, Command.SWITCH_ON): S.SWITCHED_ON,  # 5 (disable operation)
    (S.SWITCHED_ON, Command.SHUTDOWN): S.READY_TO_SWITCH_ON,  # 6
    (S.READY_TO_SWITCH_ON, Command.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,  # 7
    (S.READY_TO_SWITCH_ON, Command.QUICK_STOP): S.SWITCH_ON_DISABLED,  # 7
    (S.OPERATION_ENABLED, Command.SHUTDOWN): S.READY_TO_SWITCH_ON,  # 8
    (S.OPERATION_ENABLED, Command.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,  # 9
    (S.SWITCHED_ON, Command.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,  # 10
    (S.SWITCHED_ON, Command.QUICK_STOP): S.SWITCH_ON_DISABLED,  # 10
    (S.OPERATION_ENABLED, Command.QUICK_STOP): S.QUICK_STOP_ACTIVE,  # 11
    (S.QUICK_STOP_ACTIVE, Command.DISABLE_VOLTAGE): S.SWITCH_ON_DISABLED,  # 12
    (S.QUICK_STOP_ACTIVE, Command.ENABLE_OPERATION): S.OPERATION_ENABLED,  # 16
}

POWERED = frozenset({S.OPERATION_ENABLED, S.QUICK_STOP_ACTIVE})  # the power stage is on
FAULTED = frozenset({S.FAULT_REACTION_ACTIVE, S.FAULT})


def state_of(statusword: int) -> Cia402State | None:
    """The state a statusword codes, or None for a coding no state has."""
    for state, (mask, value) in STATUSWORD.items():
        if statusword & mask == value:
            return state
    return None


def statusword(state: Cia402State, *, limit: bool = False, warning: bool = False) -> int:
    word = STATUSWORD[state][1] | REMOTE
    if state in POWERED:
        word |= VOLTAGE_ENABLED
    if limit:
        word |= INTERNAL_LIMIT
    if warning:
        word |= WARNING
    return word


def command_of(controlword: int) -> Command | None:
    """The command a controlword gives (the fault reset's edge aside), or None."""
    for command, (mask, value) in CONTROLWORD.items():
        if controlword & mask == value:
            return command
    return None


def after(state: Cia402State, controlword: int, previous_controlword: int) -> Cia402State:
    """The drive's state after this controlword (and a fault reset on bit 7's rising edge)."""
    if state is S.FAULT:
        if controlword & 0x80 and not previous_controlword & 0x80:
            return S.SWITCH_ON_DISABLED  # 15
        return state
    if state in (S.FAULT_REACTION_ACTIVE, S.NOT_READY_TO_SWITCH_ON):
        return state  # left by the drive itself
    command = command_of(controlword)
    return TRANSITIONS.get((state, command), state) if command is not None else state


# what the gateway sends to walk a drive from each state towards operation enabled
TOWARDS_ENABLED = {
    S.SWITCH_ON_DISABLED: Command.SHUTDOWN,
    S.READY_TO_SWITCH_ON: Command.SWITCH_ON,
    S.SWITCHED_ON: Command.ENABLE_OPERATION,
    S.OPERATION_ENABLED: Command.ENABLE_OPERATION,
    S.QUICK_STOP_ACTIVE: Command.DISABLE_VOLTAGE,  # a quick stop is left through switch on disabled
}


def controlword_for(state: Cia402State | None, enable: bool, fault_reset: bool, quick_stop: bool = False) -> int:
    """The controlword that moves a drive in `state` towards what the axis asks."""
    if state in FAULTED or state is None or state is S.NOT_READY_TO_SWITCH_ON:
        return Command.FAULT_RESET.value if fault_reset and state is S.FAULT else Command.DISABLE_VOLTAGE.value
    if quick_stop:  # an e-stop: quick stop from operation enabled, then held off until a reset
        return Command.QUICK_STOP.value if state is S.OPERATION_ENABLED else Command.DISABLE_VOLTAGE.value
    if not enable:  # power off: shutdown (8) from operation enabled, leave a quick stop by 12
        if state in (S.QUICK_STOP_ACTIVE, S.SWITCH_ON_DISABLED):
            return Command.DISABLE_VOLTAGE.value
        return Command.SHUTDOWN.value
    return TOWARDS_ENABLED[state].value
