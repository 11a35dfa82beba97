"""Shaft-torque estimate from the motor side (TU/e report eq. 2.1): T̂ = (Tm − Ĵm·s·ωm)/(tfilt·s + 1).

Tm is the torque the gateway commanded last cycle (the drive's torque loop follows it within its
delay and lag); ωm is the drive's reported speed. Both are referred to the gearbox output.
"""

from __future__ import annotations

import math

from gateway.control.filters import DiscreteFilter, lag


class ShaftTorqueObserver:
    """With a motor friction model (viscous cm, Coulomb Fm smoothed over coulomb_speed) the friction
    the motor loses before the gear is taken out too: T̂ = (Tm − Ĵm·s·ωm − ĉm·ωm − F̂m·sgn ωm)/(tfilt·s + 1)."""

    def __init__(self, motor_inertia: float, filter_time: float, dt: float, *, viscous: float = 0.0,
                 coulomb: float = 0.0, coulomb_speed: float = 1.0):
        self.jm = motor_inertia
        self.viscous, self.coulomb, self.coulomb_speed = viscous, coulomb, coulomb_speed
        self._torque = lag(filter_time, dt)
        self._accel = DiscreteFilter.from_continuous([1.0, 0.0], [filter_time, 1.0], dt)  # s/(τs + 1)
        self.value = 0.0
        self._primed = False

    def reset(self) -> None:
        """Start again from the next sample, taken as steady (the torque all reaches the shaft)."""
        self._primed = False

    def step(self, motor_torque: float, motor_speed: float) -> float:
        if self.viscous or self.coulomb:
            motor_torque -= self.viscous * motor_speed + self.coulomb * math.tanh(motor_speed / self.coulomb_speed)
        if not self._primed:
            self._torque.reset(motor_torque)
            self._accel.reset(motor_speed)
            self._primed = True
        self.value = self._torque.step(motor_torque) - self.jm * self._accel.step(motor_speed)
        return self.value


def observer_for(model, filter_time: float, dt: float) -> ShaftTorqueObserver:
    """The observer of a compensator's drive model (its inertia and motor friction)."""
    return ShaftTorqueObserver(model.motor_inertia, filter_time, dt, viscous=model.motor_viscous,
                               coulomb=model.motor_coulomb, coulomb_speed=model.coulomb_speed)


def load_friction(model, velocity: float) -> float:
    """The model's Coulomb friction of the load at this speed: F̂l·sgn θ̇, smoothed over coulomb_speed."""
    return model.load_coulomb * math.tanh(velocity / model.coulomb_speed)


def load_torque(model, gravity, position: float, velocity: float, acceleration: float) -> float:
    """The shaft torque that moves the load so, by the model: Ĵl·θ̈ + ĉl·θ̇ + F̂l·sgn θ̇ (smoothed over
    coulomb_speed) + Tg(θ) (gravity None: no weight). The torque inverse predicts it from the
    reference; the load-side observer measures it from the load encoder."""
    torque = model.load_inertia * acceleration + model.load_viscous * velocity + load_friction(model, velocity)
    return torque + gravity(position) if gravity is not None else torque


class LoadTorqueObserver:
    """Shaft-torque estimate from the load side: what accelerates the load against its friction and
    weight, T_L = load_torque(θl, θ̇l, θ̈l), with θl through 1/(τs + 1)² (the load encoder's steps
    differentiated twice need it). step's `other` goes through the same filter, so that what is
    compared with T_L lines up with it in time."""

    def __init__(self, model, filter_time: float, dt: float, gravity=None):
        self.model = model
        self.gravity = gravity
        den = [filter_time * filter_time, 2.0 * filter_time, 1.0]
        self._position = DiscreteFilter.from_continuous([1.0], den, dt)
        self._velocity = DiscreteFilter.from_continuous([1.0, 0.0], den, dt)
        self._acceleration = DiscreteFilter.from_continuous([1.0, 0.0, 0.0], den, dt)
        self._other = DiscreteFilter.from_continuous([1.0], den, dt)
        self._primed = False

    def step(self, load_position: float, other: float) -> tuple[float, float]:
        """(T_L, `other` filtered alike) for this sample."""
        if not self._primed:
            for f in (self._position, self._velocity, self._acceleration):
                f.reset(load_position)
            self._other.reset(other)
            self._primed = True
        p = self._position.step(load_position)
        v = self._velocity.step(load_position)
        a = self._acceleration.step(load_position)
        return load_torque(self.model, self.gravity, p, v, a), self._other.step(other)
