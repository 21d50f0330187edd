"""LL-PSO's and TPCSO's sweeps (``swarm_kernel.price_absorb``) against ask and tell.

The learners (LL-PSO) or losers (TPCSO) priced through the terrain problem's compiled cost
and absorbed in one pass must give ask/tell's numbers: the whole curve, best and state.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.runner import Budget, Counter, run, start
from uavbench.experiments.seeding import run_rng
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

LLSO, TPCSO = ALGORITHMS["llso"], ALGORITHMS["tpcso"]


def _e1(cost: str, threats: bool):
    fields = {**read_config("e1"), "data_dir": None, "cost": cost, "backend": "numba"}
    return build_problem(fields if threats else {**fields, "threats": []})


CASES = [
    (LLSO, LLSO.Params(population_size=120)),
    (LLSO, replace(LLSO.Params(population_size=105), harmonised=True)),
    (TPCSO, TPCSO.Params(population_size=90, iterations=9)),
    (TPCSO, replace(TPCSO.Params(population_size=61, iterations=9), split="resplit",
                    phase2_exemplar="other_best")),
]


@pytest.mark.parametrize(("algorithm", "params"), CASES)
@pytest.mark.parametrize(("cost", "threats"), [("spso", True), ("paper", False)])
def test_the_sweep_gives_ask_and_tells_run(algorithm, params, cost, threats):
    problem = _e1(cost, threats)
    told, swept = (run(algorithm, params, problem, Budget(iterations=9),
                       run_rng(4, algorithm.name, problem.name), max_redraws=1000,
                       row_kernels=row_kernels) for row_kernels in (False, True))
    assert swept.best_f == told.best_f and np.array_equal(swept.best_x, told.best_x)
    assert swept.curve.equals(told.curve) and swept.evaluations == told.evaluations


@pytest.mark.parametrize(("algorithm", "params"), CASES[::2])
def test_the_swept_state_is_the_told_state(algorithm, params):
    problem = _e1("spso", False)
    first = start(algorithm, params, problem, np.random.default_rng(3), Counter(), 1000)
    a, b = np.random.default_rng(8), np.random.default_rng(8)
    swept = told = first
    for _ in range(4):
        swept, costs = algorithm.sweep(params, swept, a, problem.row_kernel())
        asked, X = algorithm.ask(params, told, b)
        told = algorithm.tell(params, asked, X, problem.evaluate(X))
        assert np.array_equal(costs, problem.evaluate(X))
        for field in ("X", "V", "fitness", "best_x"):
            assert np.array_equal(getattr(swept, field), getattr(told, field)), field
        assert (swept.best_f, swept.iteration, swept.w) == (told.best_f, told.iteration, told.w)
    assert (swept.fitness < first.fitness).any()  # moved rows were absorbed: not idle
    assert a.random() == b.random()


def test_another_kernel_or_an_uninitialised_state_is_declined():
    problem = _e1("spso", True)
    params = LLSO.Params(population_size=60, level_pool=(4,))
    state, _ = LLSO.init(params, *problem.bounds, np.random.default_rng(0))
    assert LLSO.sweep(params, state, np.random.default_rng(0), problem.row_kernel()) is None
    started = start(LLSO, params, problem, np.random.default_rng(0), Counter())
    assert LLSO.sweep(params, started, np.random.default_rng(0), ("another", ())) is None
