"""The tuning's search (sans-I/O: propose, tell): it refines a point that is already good in
most of its parameters, moves only a few of them per candidate, shrinks its step after a round
that finds nothing better, and is repeatable."""

from __future__ import annotations

import random

from gateway.tuning.search import FIRST_STEP, MAX_MOVED, ROUND, SHRINK, Search
from gateway.tuning.space import SPACES

SPACE = SPACES["torque_inverse"]


def _run(search: Search, f) -> Search:
    while not search.done:
        points = search.propose()
        search.tell(points, [f(p) for p in points])
    return search


def _cliff_cost(opt: dict[str, float]):
    """Quadratic about the optimum, with a cliff a little way off each parameter's best value (as
    the library's cost has: a fade that lets turbulence through, a crossing that never finishes)."""
    def f(values):
        d = [abs(p.where(values[p.name]) - opt[p.name]) for p in SPACE]
        return sum(x * x for x in d) + sum(10.0 for x in d if x > 0.35)
    return f


def test_it_finds_the_one_parameter_that_is_off_in_a_point_good_in_the_rest():
    found = []
    for seed in range(16):
        r = random.Random(seed)
        opt = {p.name: r.uniform(0.3, 0.7) for p in SPACE}
        off = r.choice(SPACE).name
        start = {p.name: p.at(opt[p.name] + (0.3 if p.name == off else 0.0)) for p in SPACE}
        f = _cliff_cost(opt)
        best = _run(Search(SPACE, start, seed, 6 * ROUND), f).best[1]
        found.append(best / f(start))
    # A search moving every parameter at once by a quarter of its range leaves 0.62 of the error
    # at the median and 0.84 at worst here.
    assert sorted(found)[len(found) // 2] < 0.45, found
    assert max(found) < 0.75, found


def test_a_refinement_moves_a_few_parameters_and_the_step_shrinks_after_a_round_without_progress():
    start = {p.name: p.at(0.5) for p in SPACE}
    s = Search(SPACE, start, seed=1, budget=4 * ROUND)
    s.tell(s.propose(), [0.0] + [1.0] * (ROUND - 1))  # the start is best and stays so
    steps = []
    for _ in range(3):
        points = s.propose()
        steps.append(s.step)
        for p in points:
            moved = [k for k in p if p[k] != start[k]]
            assert 1 <= len(moved) <= MAX_MOVED, moved
        s.tell(points, [1.0] * len(points))
    assert steps == [FIRST_STEP, FIRST_STEP * SHRINK, FIRST_STEP * SHRINK ** 2]


def test_the_same_seed_searches_the_same_points():
    opt = {p.name: 0.4 for p in SPACE}
    start = {p.name: p.at(0.6) for p in SPACE}
    a, b = (_run(Search(SPACE, start, 5, 3 * ROUND), _cliff_cost(opt)) for _ in range(2))
    assert a.tried == b.tried
