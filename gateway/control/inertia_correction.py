"""On-line correction of the feed-forward inertia: feedback-error learning.

The torque inverse feeds forward (Ĵm + Ĵl)·ÿd. Where the model's inertia is off, the position loop
makes up the difference, late and with a tracking error. What the loop adds is fitted, by least
squares with a fading memory, against the reference's acceleration, velocity, friction sign,
position and a constant (all through the same low-pass, so that the loop's fast work does not read
as inertia); the acceleration's coefficient is the inertia the loop is supplying. Fed forward, it
takes that work off the loop. It is bounded (by default it only takes inertia off: on fast
multisines the loop's lag reads as extra inertia, and adding it cost seat shock) and scaled by the
share of play compensation in force, so that it is off where the controller has faded back to the
plain loop (weak swings, broadband turbulence, after a reset). Kawato's feedback-error learning,
with the loop's output as the learning signal."""

from __future__ import annotations

import math

import numpy as np

from gateway.config.schema import DriveModelConfig, InertiaAdaptationConfig
from gateway.control.base import Reference

REGRESSORS = 5  # acceleration, velocity, friction sign, position, constant


class InertiaCorrection:
    """step() takes the reference, what the loop added last cycle and the share of compensation in
    force, and returns the inertia ΔĴ (kg·m², ≤ 0 by default) to add to Ĵm + Ĵl this cycle."""

    def __init__(self, cfg: InertiaAdaptationConfig, model: DriveModelConfig):
        self.cfg = cfg
        self.inertia = model.motor_inertia + model.load_inertia
        self.coulomb_speed = model.coulomb_speed
        self.reset()

    def reset(self) -> None:
        self._gram = np.zeros((REGRESSORS, REGRESSORS))
        self._moment = np.zeros(REGRESSORS)
        self._stage1 = np.zeros(REGRESSORS + 1)
        self._stage2 = np.zeros(REGRESSORS + 1)
        self._excitation = 0.0  # ∫ λ·(filtered acceleration)² dt, (rad/s²)²·s
        self._previous: tuple[np.ndarray, float] | None = None  # regressors and ΔĴ applied last cycle
        self._since_solve = 0.0
        self.fitted = 0.0  # kg·m²: the bounded fit
        self.applied = 0.0  # kg·m²: the fit times the compensation share (what the feed-forward got)

    def step(self, reference: Reference, loop_output: float | None, share: float, dt: float) -> float:
        c = self.cfg
        if self._previous is not None and loop_output is not None and math.isfinite(loop_output):
            regressors, applied = self._previous
            # What the loop added plus what the correction already fed forward: the inertia torque the
            # model's feed-forward missed.
            self._learn(regressors, loop_output + applied * regressors[0], dt)
        self._since_solve += dt
        if self._since_solve >= c.update_period:
            self._since_solve = 0.0
            self._solve()
        share = min(1.0, max(0.0, share))
        self.applied = self.fitted * share
        velocity = reference.velocity
        regressors = np.array([reference.acceleration, velocity, math.tanh(velocity / self.coulomb_speed),
                               reference.position, 1.0])
        self._previous = (regressors, self.applied) if np.all(np.isfinite(regressors)) else None
        return self.applied

    def _learn(self, regressors: np.ndarray, target: float, dt: float) -> None:
        k = min(1.0, dt * self.cfg.bandwidth)
        sample = np.append(regressors, target)
        self._stage1 += k * (sample - self._stage1)
        self._stage2 += k * (self._stage1 - self._stage2)
        phi, y = self._stage2[:-1], self._stage2[-1]
        forget = math.exp(-dt / self.cfg.memory)
        self._gram *= forget
        self._gram += np.outer(phi, phi)
        self._moment *= forget
        self._moment += phi * y
        self._excitation = forget * self._excitation + phi[0] * phi[0] * dt

    def _solve(self) -> None:
        c = self.cfg
        if self._excitation <= 0.0 or self._excitation < c.min_excitation ** 2 * c.memory:
            return  # too little acceleration in memory to tell inertia from the rest
        ridge = 1e-9 * (np.trace(self._gram) + 1.0)
        try:
            theta = np.linalg.solve(self._gram + ridge * np.eye(REGRESSORS), self._moment)
        except np.linalg.LinAlgError:
            return
        if math.isfinite(theta[0]):
            self.fitted = float(min(c.max_increase * self.inertia, max(-c.max_reduction * self.inertia, theta[0])))
