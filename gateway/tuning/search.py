"""The search of `lashgate tune`: sans-I/O, seeded, repeatable.

Rounds of a fixed size (so the result does not depend on how many cores evaluate them). The
first holds the present parameters and points of a scrambled grid over the space (for a machine
whose present parameters are far off). Each next round refines the best point so far: every
candidate moves one to `MAX_MOVED` of its parameters, chosen at random, by a Gaussian step in the
parameter's unit interval (log-scaled where the parameter is). The step starts at `FIRST_STEP`;
it stays while a round finds a better point and shrinks by `SHRINK` after a round that does not.
(Moving all parameters at once by a quarter of their range, as a plain random search does,
almost never improves a point that is already good in ten dimensions.) `tell` takes each
candidate's cost in the order `propose` gave them.
"""

from __future__ import annotations

import math
import random

from gateway.tuning.space import Parameter

ROUND = 8
FIRST_STEP = 0.12  # of each parameter's unit interval
SHRINK = 0.6
MAX_MOVED = 3


class Search:
    def __init__(self, space: tuple[Parameter, ...], start: dict[str, float], seed: int, budget: int):
        self.space, self.start, self.budget = space, start, budget
        self.rng = random.Random(seed)
        self.tried: list[tuple[dict[str, float], float]] = []
        self.step = FIRST_STEP
        self._round = 0
        self._best_before = math.inf  # the best cost when the last round was proposed

    @property
    def done(self) -> bool:
        return len(self.tried) >= self.budget

    @property
    def best(self) -> tuple[dict[str, float], float]:
        return min(self.tried, key=lambda pc: pc[1])

    def propose(self) -> list[dict[str, float]]:
        n = min(ROUND, self.budget - len(self.tried))
        if n <= 0:
            return []
        if self._round == 0:
            points = [dict(self.start)] + [self._grid_point(k, n - 1) for k in range(n - 1)]
        else:
            best, best_cost = self.best
            if self._round > 1 and not best_cost < self._best_before:
                self.step *= SHRINK
            self._best_before = best_cost
            points = [self._perturbed(best) for _ in range(n)]
        self._round += 1
        return points

    def tell(self, points: list[dict[str, float]], costs: list[float]) -> None:
        self.tried += list(zip(points, costs))

    def _grid_point(self, k: int, n: int) -> dict[str, float]:
        """Stratified in each dimension (a Latin hypercube row), the strata shuffled per dimension."""
        if not hasattr(self, "_strata"):
            self._strata = {p.name: self.rng.sample(range(max(n, 1)), max(n, 1)) for p in self.space}
        return {p.name: p.at((self._strata[p.name][k] + self.rng.random()) / max(n, 1)) for p in self.space}

    def _perturbed(self, point: dict[str, float]) -> dict[str, float]:
        moved = set(p.name for p in self.rng.sample(self.space, self.rng.randint(1, min(MAX_MOVED, len(self.space)))))
        return {p.name: p.at(p.where(point[p.name]) + self.rng.gauss(0.0, self.step)) if p.name in moved
                else point[p.name] for p in self.space}
