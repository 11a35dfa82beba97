"""What a controller is given and what it returns.

Treat a Reference and an AxisFeedback as values: nothing changes one once made. They are not
frozen because a frozen dataclass costs three times as much to build (2.0 against 0.6 µs), and
every axis builds several a cycle."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(slots=True)
class Reference:
    """Where the axis should be: position (rad), velocity (rad/s), acceleration (rad/s²) at the
    gearbox output. A speed loop reads only velocity and acceleration."""

    position: float = 0.0
    velocity: float = 0.0
    acceleration: float = 0.0


@dataclass(slots=True)
class AxisFeedback:
    """What the gateway knows of an axis this cycle, referred to the gearbox output."""

    motor_position: float  # rad, unwrapped
    motor_velocity: float  # rad/s
    load_position: float | None  # rad, unwrapped; None without a load encoder
    last_torque: float  # N·m, the command sent last cycle (after limits)
    fresh: bool = True  # this cycle's feedback all came in (False: some position is last cycle's)


class Controller(Protocol):
    def step(self, reference: Reference, feedback: AxisFeedback, dt: float) -> float:
        """The torque (N·m at the output) for this cycle, before limits."""

    def reset(self, torque: float = 0.0) -> None:
        """Clear the state; start bumplessly at this torque."""
