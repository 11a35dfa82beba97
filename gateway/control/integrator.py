"""A clamped integral term, shared by the controllers that have one."""

from __future__ import annotations


class ClampedIntegral:
    """The running integral of gain·error·dt, in N·m, held within ±limit (anti-windup)."""

    def __init__(self, limit: float):
        self.limit = limit
        self.value = 0.0

    def reset(self, value: float = 0.0) -> None:
        self.value = max(-self.limit, min(self.limit, value))

    def add(self, increment: float) -> float:
        self.value = max(-self.limit, min(self.limit, self.value + increment))
        return self.value


class IntegratingController:
    """Base of the controllers whose state is one clamped integral; reset() preloads it so the
    controller starts bumplessly at a given torque."""

    def __init__(self, cfg):
        self.cfg = cfg
        self.integral = ClampedIntegral(cfg.integral_limit)

    def reset(self, torque: float = 0.0) -> None:
        self.integral.reset(torque)
