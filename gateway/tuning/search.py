"""The search of `lashgate tune`: sans-I/O, seeded, repeatable.

Rounds of a fixed size (so the result does not depend on how many cores evaluate them): the
first holds the present parameters and points of a scrambled grid over the space; each next
round perturbs the best point so far, with a step that shrinks each round. `tell` takes each
candidate's cost in the order `propose` gave them.
"""

from __future__ import annotations

import random

from gateway.tuning.space import Parameter

ROUND = 8


class Search:
    def __init__(self, space: tuple[Parameter, ...], start: dict[str, float], seed: int, budget: int):
        self.space, self.start, self.budget = space, start, budget
        self.rng = random.Random(seed)
        self.tried: list[tuple[dict[str, float], float]] = []
        self._round = 0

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
            best, _ = self.best
            scale = 0.25 * 0.6 ** (self._round - 1)
            points = [self._perturbed(best, scale) for _ in range(n)]
        self._round += 1
        return points

    def tell(self, points: list[dict[str, float]], costs: list[float]) -> None:
        self.tried += list(zip(points, costs))

    def _grid_point(self, k: int, n: int) -> dict[str, float]:
        """Stratified in each dimension (a Latin hypercube row), the strata shuffled per dimension."""
        if not hasattr(self, "_strata"):
            self._strata = {p.name: self.rng.sample(range(max(n, 1)), max(n, 1)) for p in self.space}
        return {p.name: p.at((self._strata[p.name][k] + self.rng.random()) / max(n, 1)) for p in self.space}

    def _perturbed(self, point: dict[str, float], scale: float) -> dict[str, float]:
        return {p.name: p.at(p.where(point[p.name]) + self.rng.gauss(0.0, scale)) for p in self.space}
