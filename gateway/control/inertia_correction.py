"""On-line correction of the feed-forward inertia and Coulomb friction: feedback-error learning.

The torque inverse feeds forward (Ĵm + Ĵl)·ÿd. Where the model's inertia is off, the position loop
makes up the difference, late and with a tracking error. What the loop adds is fitted, by least
squares with a fading memory, against the reference's acceleration, velocity, friction sign,
position and a constant (all through the same low-pass, so that the loop's fast work does not read
as inertia); the acceleration's coefficient is the inertia the loop is supplying. Fed forward, it
takes that work off the loop. It is bounded (by default it only takes inertia off: on fast
multisines the loop's lag reads as extra inertia, and adding it cost seat shock) and scaled by the
share of play compensation in force, so that it is off where the controller has faded back to the
plain loop (weak swings, broadband turbulence, after a reset). Kawato's feedback-error learning,
with the loop's output as the learning signal.

The friction sign's coefficient, with the Coulomb friction the feed-forward already held added to
what the loop added, is the friction the axis needs: over the model's F̂m + F̂l it is a scale on the
model's Coulomb terms (`friction_scale`), which the torque inverse applies to its predicted torque
and its feed-forward. Bounded too: by default it only takes friction off (a plant with less friction
than the model: the feed-forward's friction, its sign flipped by every reversal of a turbulence,
costs torque that does no work); on a plant with more, feeding the whole of it forward cost torque.
It is not scaled by the compensation share: the Coulomb terms it scales are themselves faded."""

from __future__ import annotations

import math

import numpy as np

from gateway.config.schema import DriveModelConfig, InertiaAdaptationConfig
from gateway.control.base import Reference

REGRESSORS = 5  # acceleration, velocity, friction sign, position, constant
_PAIRS = [(i, j) for i in range(REGRESSORS) for j in range(i, REGRESSORS)]  # the Gram matrix's upper triangle, row by row


class InertiaCorrection:
    """step() takes the reference, what the loop added last cycle and the share of compensation in
    force, and returns the inertia ΔĴ (kg·m², ≤ 0 by default) to add to Ĵm + Ĵl this cycle; given the
    Coulomb friction torque the feed-forward holds this cycle, it learns `friction_scale` too."""

    def __init__(self, cfg: InertiaAdaptationConfig, model: DriveModelConfig):
        self.cfg = cfg
        self.inertia = model.motor_inertia + model.load_inertia
        self.coulomb_speed = model.coulomb_speed
        self.friction = model.motor_coulomb + model.load_coulomb  # N·m: what friction_scale multiplies
        self.corrects_friction = self.friction > 0.0 and (cfg.max_friction_reduction > 0.0
                                                          or cfg.max_friction_increase > 0.0)
        self.reset()

    def reset(self) -> None:
        # Plain floats, not arrays: at five regressors numpy's per-call overhead is most of the cost.
        self._gram = [0.0] * len(_PAIRS)
        self._moment = [0.0] * REGRESSORS
        self._stage1 = [0.0] * (REGRESSORS + 1)
        self._stage2 = [0.0] * (REGRESSORS + 1)
        self._dt = self._k = self._forget = math.nan  # the last step's dt and its factors
        self._excitation = 0.0  # ∫ λ·(filtered acceleration)² dt, (rad/s²)²·s
        # regressors, ΔĴ applied and the Coulomb friction fed forward last cycle
        self._previous: tuple[tuple[float, ...], float, float] | None = None
        self._since_solve = 0.0
        self.fitted = 0.0  # kg·m²: the bounded fit
        self.applied = 0.0  # kg·m²: the fit times the compensation share (what the feed-forward got)
        self.friction_scale = 1.0  # on the model's Coulomb frictions, bounded

    def step(self, reference: Reference, loop_output: float | None, share: float, dt: float,
             friction_fed: float = 0.0) -> float:
        """`friction_fed`: the Coulomb friction torque (N·m) in this cycle's feed-forward."""
        c = self.cfg
        if self._previous is not None and loop_output is not None and math.isfinite(loop_output):
            regressors, applied, fed = self._previous
            # What the loop added plus what the correction already fed forward: the inertia torque the
            # model's feed-forward missed; and, with the friction it held, the friction the axis needs.
            self._learn(regressors, loop_output + applied * regressors[0] + fed, dt)
        self._since_solve += dt
        if self._since_solve >= c.update_period:
            self._since_solve = 0.0
            self._solve()
        share = min(1.0, max(0.0, share))
        self.applied = self.fitted * share
        velocity = reference.velocity
        regressors = (reference.acceleration, velocity, math.tanh(velocity / self.coulomb_speed),
                      reference.position, 1.0)
        fed = friction_fed if self.corrects_friction and math.isfinite(friction_fed) else 0.0
        self._previous = (regressors, self.applied, fed) if all(map(math.isfinite, regressors)) else None
        return self.applied

    def _learn(self, regressors: tuple[float, ...], target: float, dt: float) -> None:
        # written out over the two low-pass stages of the five regressors and the target, the Gram
        # matrix's 15 entries (in _PAIRS order) and the moment's 5: this runs every cycle of every
        # axis, and a loop over them cost twice the time
        if dt != self._dt:  # the factors of a step of dt (the cycle's, all but always the last one's)
            self._dt, self._k, self._forget = dt, min(1.0, dt * self.cfg.bandwidth), math.exp(-dt / self.cfg.memory)
        k, forget = self._k, self._forget
        s1, s2 = self._stage1, self._stage2
        x0, x1, x2, x3, x4 = regressors
        f0 = s1[0] = s1[0] + k * (x0 - s1[0])
        f1 = s1[1] = s1[1] + k * (x1 - s1[1])
        f2 = s1[2] = s1[2] + k * (x2 - s1[2])
        f3 = s1[3] = s1[3] + k * (x3 - s1[3])
        f4 = s1[4] = s1[4] + k * (x4 - s1[4])
        f5 = s1[5] = s1[5] + k * (target - s1[5])
        p0 = s2[0] = s2[0] + k * (f0 - s2[0])
        p1 = s2[1] = s2[1] + k * (f1 - s2[1])
        p2 = s2[2] = s2[2] + k * (f2 - s2[2])
        p3 = s2[3] = s2[3] + k * (f3 - s2[3])
        p4 = s2[4] = s2[4] + k * (f4 - s2[4])
        y = s2[5] = s2[5] + k * (f5 - s2[5])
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
        m = self._moment
        m[0] = forget * m[0] + p0 * y
        m[1] = forget * m[1] + p1 * y
        m[2] = forget * m[2] + p2 * y
        m[3] = forget * m[3] + p3 * y
        m[4] = forget * m[4] + p4 * y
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
        if self.corrects_friction and math.isfinite(theta[2]):
            self.friction_scale = float(min(1.0 + c.max_friction_increase,
                                            max(1.0 - c.max_friction_reduction, theta[2] / self.friction)))
