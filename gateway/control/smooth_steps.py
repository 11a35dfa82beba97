"""The C¹ steps the torque inverse and its pieces blend with: zero slope at both ends, so that a
blend between two states never kinks."""

from __future__ import annotations


def smooth_step(x: float) -> float:
    """S(x) = (3x − x³)/2 on [−1, 1], ±1 outside: C¹, zero slope at both ends."""
    if x >= 1.0:
        return 1.0
    if x <= -1.0:
        return -1.0
    return 0.5 * x * (3.0 - x * x)


def smooth_rise(u: float) -> float:
    """0 at u ≤ 0, 1 at u ≥ 1, smooth_step between: (S(2u − 1) + 1)/2, written out (it runs
    several times a cycle on every axis)."""
    x = 2.0 * u - 1.0
    if x >= 1.0:
        return 1.0
    if x <= -1.0:
        return 0.0
    return 0.5 * (0.5 * x * (3.0 - x * x) + 1.0)
