"""Shaft-torque estimate from the motor side (seed 001 eq. 2.1): T̂ = (Tm − Ĵm·s·ωm)/(tfilt·s + 1).

Tm is the torque the gateway commanded last cycle (the drive's torque loop follows it within its
delay and lag); ωm is the drive's reported speed. Both are referred to the gearbox output.
"""

from __future__ import annotations

from gateway.control.filters import DiscreteFilter, lag


class ShaftTorqueObserver:
    def __init__(self, motor_inertia: float, filter_time: float, dt: float):
        self.jm = motor_inertia
        self._torque = lag(filter_time, dt)
        self._accel = DiscreteFilter.from_continuous([1.0, 0.0], [filter_time, 1.0], dt)  # s/(τs + 1)
        self.value = 0.0
        self._primed = False

    def reset(self) -> None:
        """Start again from the next sample, taken as steady (the torque all reaches the shaft)."""
        self._primed = False

    def step(self, motor_torque: float, motor_speed: float) -> float:
        if not self._primed:
            self._torque.reset(motor_torque)
            self._accel.reset(motor_speed)
            self._primed = True
        self.value = self._torque.step(motor_torque) - self.jm * self._accel.step(motor_speed)
        return self.value
