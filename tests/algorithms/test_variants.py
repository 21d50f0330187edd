"""Runs of the non-default variants of the baselines (and the defaults), one table of cases:
determinism, bounds and a convergence smoke, and recovery from an all-infeasible start."""

from __future__ import annotations

import numpy as np
import pytest
from recording import Recording
from test_operators_evolutionary import CASES as EVOLUTIONARY
from test_operators_swarm import CASES as SWARM

from uavbench.experiments.runner import Budget, Counter, iterate, run, start
from uavbench.experiments.seeding import run_rng
from uavbench.problems import Sphere

CASES = {**EVOLUTIONARY, **SWARM}


@pytest.mark.parametrize("case", sorted(CASES))
def test_determinism(case: str) -> None:
    algorithm, fields = CASES[case]
    params = algorithm.Params(population_size=40, **fields)

    def once(seed: int):
        return run(algorithm, params, Sphere(dim=5), Budget(10), run_rng(seed, case, "sphere"))

    a, b, c = once(1), once(1), once(2)
    np.testing.assert_array_equal(a.best_x, b.best_x)
    np.testing.assert_array_equal(a.curve["best"], b.curve["best"])
    assert not np.array_equal(a.best_x, c.best_x)


@pytest.mark.parametrize("case", sorted(CASES))
def test_convergence_smoke_and_bounds(case: str) -> None:
    algorithm, fields = CASES[case]
    problem = Recording(Sphere(dim=10, shift=4.5))    # optimum near the upper bound 5.12
    result = run(algorithm, algorithm.Params(population_size=40, **fields), problem,
                 Budget(60), np.random.default_rng(4))
    best = result.curve["best"].to_numpy()
    assert (np.diff(best) <= 0).all()                   # best-so-far never worsens
    assert best[-1] < 0.02 * best[0]
    assert problem.outside <= 0.0                       # every candidate inside the box


@pytest.mark.parametrize("case", sorted(CASES))
def test_infeasible_start_recovers_without_nan(case: str) -> None:
    algorithm, fields = CASES[case]
    problem = Recording(Sphere(dim=5), inf_rows=150)    # all-inf first population and more
    with np.errstate(all="raise"):
        rng, counter = np.random.default_rng(8), Counter()
        params = algorithm.Params(population_size=40, **fields)
        state = start(algorithm, params, problem, rng, counter)
        assert algorithm.best(state)[1] == np.inf
        for _ in range(40):
            state = iterate(algorithm, params, state, problem, rng, counter)
    x, f = algorithm.best(state)
    assert np.isfinite(f) and f < 10.0 and np.isfinite(x).all()
    assert not np.isnan(state.X).any()
