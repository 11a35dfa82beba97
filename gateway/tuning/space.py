"""What `lashgate tune` may change of each compensator, and over what range.

A parameter is a field of the controller's configuration (never its model, its loop or its
play: those come from the machine and from `identify`); a range is searched on a log scale
where the parameter spans decades, linearly where it may be zero.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    name: str
    low: float
    high: float
    log: bool = False
    unit: str = ""

    def at(self, u: float) -> float:
        """The value at u in [0, 1] of the range."""
        u = min(1.0, max(0.0, u))
        if self.log:
            return math.exp(math.log(self.low) + u * (math.log(self.high) - math.log(self.low)))
        return self.low + u * (self.high - self.low)

    def where(self, value: float) -> float:
        """u in [0, 1] of a value (clipped to the range)."""
        value = min(self.high, max(self.low, value))
        if self.log:
            return (math.log(value) - math.log(self.low)) / (math.log(self.high) - math.log(self.low))
        return (value - self.low) / (self.high - self.low)


SPACES: dict[str, tuple[Parameter, ...]] = {
    "torque_inverse": (
        Parameter("band", 0.5, 40.0, log=True, unit="N·m"),
        Parameter("hysteresis", 0.0, 10.0, unit="N·m"),
        Parameter("anticipation", 0.0, 0.04, unit="s"),
        Parameter("crossing_time", 0.0, 0.2, unit="s"),
        Parameter("max_offset_speed", 0.05, 1.0, log=True, unit="rad/s"),
        Parameter("max_offset_acceleration", 0.1, 50.0, log=True, unit="rad/s²"),
        Parameter("weak_torque", 0.0, 150.0, unit="N·m"),
        Parameter("fade_time", 0.2, 5.0, log=True, unit="s"),
        Parameter("max_torque_frequency", 5.0, 40.0, log=True, unit="rad/s"),
        Parameter("strong_reversal", 0.0, 80.0, unit="N·m"),
    ),
    "linuxcnc": (
        Parameter("max_velocity", 0.005, 0.5, log=True, unit="rad/s"),
        Parameter("max_acceleration", 0.5, 50.0, log=True, unit="rad/s²"),
    ),
    "fuzzy_inverse": (
        Parameter("transition_speed", 0.002, 0.1, log=True, unit="rad/s"),
    ),
}


class TuneError(ValueError):
    """A tuning that cannot be done, with the reason."""


def space_of(controller) -> tuple[Parameter, ...]:
    kind = getattr(controller, "type", type(controller).__name__)
    if kind not in SPACES:
        raise TuneError(f"lashgate tune knows no parameters of a {kind!r} controller (it tunes: "
                        f"{', '.join(sorted(SPACES))})")
    return SPACES[kind]


def values_of(controller, space: tuple[Parameter, ...]) -> dict[str, float]:
    return {p.name: float(getattr(controller, p.name)) for p in space}


def changes(controller, values: dict[str, float]) -> dict:
    """The fields a tuning sets: its values, and what they need to take effect."""
    out = dict(values)
    if getattr(controller, "type", None) == "fuzzy_inverse" and "transition_speed" in out:
        out["basis"] = "smooth"  # the paper's indicator basis has no width to tune
    return out


def with_values(controller, values: dict[str, float]):
    return dataclasses.replace(controller, **changes(controller, values))
