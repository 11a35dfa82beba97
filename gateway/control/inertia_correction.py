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
_PAIRS = [(i, j) for i in range(REGRESSORS) for j in range(i, REGRESSORS)]  # the Gram matrix's upper triangle, row by row


class InertiaCorrection:
    """step() takes the reference, what the loop added last cycle and the share of compensation in
    force, and returns the inertia ΔĴ (kg·m², ≤ 0 by default) to add to Ĵm + Ĵl this cycle."""

    def __init__(self, cfg: InertiaAdaptationConfig, model: DriveModelConfig):
        self.cfg = cfg
        self.inertia = model.motor_inertia + model.load_inertia
        self.coulomb_speed = model.coulomb_speed
        self.reset()

    def reset(self) -> None:
        # Plain floats, not arrays: at five regressors numpy's per-call overhead is most of the cost.
        self._gram = [0.0] * len(_PAIRS)
        self._moment = [0.0] * REGRESSORS
        self._stage1 = [0.0] * (REGRESSORS + 1)
        self._stage2 = [0.0] * (REGRESSORS + 1)
        self._excitation = 0.0  # ∫ λ·(filtered acceleration)² dt, (rad/s²)²·s
        self._previous: tuple[tuple[float, ...], float] | None = None  # regressors and ΔĴ applied last cycle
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
        regressors = (reference.acceleration, velocity, math.tanh(velocity / self.coulomb_speed),
                      reference.position, 1.0)
        self._previous = (regressors, self.applied) if all(map(math.isfinite, regressors)) else None
        return self.applied

    def _learn(self, regressors: tuple[float, ...], target: float, dt: float) -> None:
        # the Gram matrix's update written out over its 15 entries, in _PAIRS order (this runs every cycle of every axis)
        k = min(1.0, dt * self.cfg.bandwidth)
        s1, s2 = self._stage1, self._stage2
        for i, x in enumerate((*regressors, target)):
            first = s1[i] = s1[i] + k * (x - s1[i])
            s2[i] += k * (first - s2[i])
        p0, p1, p2, p3, p4, y = s2
        forget = math.exp(-dt / self.cfg.memory)
        g = self._gram
        g[0] = forget * g[0] + p0 * p0
        g[1] = forget * g[1] + p0 * p1
        g[2] = forget * g[2] + p0 * p2
        g[3] = forget * g[3] + p0 * p3
        g[4] = forget * g[4] + p0 * p4
        g[5] = forget * g[5] + p1 * p1
        g[6] = forget * g[6] + p1 * p2
        g[7] = forget * g[7] + p1 * p3
        g[8] = forget * g[8] + p1 * p4
        g[9] = forget * g[9] + p2 * p2
        g[10] = forget * g[10] + p2 * p3
        g[11] = forget * g[11] + p2 * p4
        g[12] = forget * g[12] + p3 * p3
        g[13] = forget * g[13] + p3 * p4
        g[14] = forget * g[14] + p4 * p4
        self._moment = [forget * m + p * y for m, p in zip(self._moment, (p0, p1, p2, p3, p4))]
        self._excitation = forget * self._excitation + p0 * p0 * dt

    def _solve(self) -> None:
        c = self.cfg
        if self._excitation <= 0.0 or self._excitation < c.min_excitation ** 2 * c.memory:
            return  # too little acceleration in memory to tell inertia from the rest
        gram = np.empty((REGRESSORS, REGRESSORS))
        for n, (i, j) in enumerate(_PAIRS):
            gram[i, j] = gram[j, i] = self._gram[n]
        ridge = 1e-9 * (np.trace(gram) + 1.0)
        try:
            theta = np.linalg.solve(gram + ridge * np.eye(REGRESSORS), np.array(self._moment))
        except np.linalg.LinAlgError:
            return
        if math.isfinite(theta[0]):
            self.fitted = float(min(c.max_increase * self.inertia, max(-c.max_reduction * self.inertia, theta[0])))
