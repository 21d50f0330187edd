"""Convergence tier (slow): every optimizer reaches an explicit tolerance within a budget.

Sphere and Rastrigin in 10 dimensions, population 200, 200 iterations, seeds 0-4. A random
point costs ~80 (sphere) and ~180 (Rastrigin) on [-5.12, 5.12]^10; the tolerances below are
about ten times what the worst seed reached when they were set (measured on this suite's
2-core machine), so a broken operator fails while noise does not.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.runner import Budget, run
from uavbench.experiments.seeding import run_rng
from uavbench.problems import Rastrigin, Sphere

pytestmark = pytest.mark.slow

TOLERANCE = {"sphere": 1e-5, "rastrigin": 25.0}


def _finals(key: str, problem) -> np.ndarray:
    algorithm = ALGORITHMS[key]
    params = replace(algorithm.Params(), population_size=200)
    if hasattr(params, "iterations"):  # schedules with a horizon (TPCSO, ACVDEPSO)
        params = replace(params, iterations=200)
    return np.array([run(algorithm, params, problem, Budget(iterations=200),
                         run_rng(seed, key, problem.name)).best_f for seed in range(5)])


@pytest.mark.parametrize("key", sorted(ALGORITHMS))
@pytest.mark.parametrize("problem", [Sphere(dim=10), Rastrigin(dim=10)], ids=lambda p: p.name)
def test_reaches_the_tolerance_within_the_budget(key, problem):
    finals = _finals(key, problem)
    assert np.all(finals < TOLERANCE[problem.name]), finals


def test_fwlpso_beats_a_random_search_of_the_same_budget():
    problem = Rastrigin(dim=10)
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds
    random_best = problem.evaluate(lower + (upper - lower) * rng.random((200 * 201, 10))).min()
    assert np.median(_finals("fwlpso", problem)) < random_best / 5
