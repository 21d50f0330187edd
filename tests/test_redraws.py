"""The protocol's initial redraws in one compiled loop (an algorithm's ``redraws``,
``algorithms/redraw_kernel.py``) against ``init`` and ``evaluate`` once per redraw.

Same seed, same numbers: the state the first ``tell`` leaves, the evaluations counted and
the generator's state, when a finite path is found and when the redraws run out; a
declaration that does not draw as ``init`` does is refused, naming the algorithm; the loop
declines (and leaves the generator as it was) where it cannot draw or price as ``init`` and
the problem would.
"""

from __future__ import annotations

from dataclasses import fields, replace

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.algorithms.base import box_redraws, population_draws
from uavbench.experiments.runner import Counter, check_bounds, start
from uavbench.experiments.seeding import run_rng
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

REDRAWING = [key for key, algorithm in ALGORITHMS.items() if algorithm.redraws is not None]


def _problem(encoding: str, cost: str = "paper"):
    return build_problem({**read_config("e1"), "data_dir": None, "cost": cost,
                          "encoding": encoding})


def _params(algorithm, **extra):
    if algorithm.name == "llso":  # its level pool must fit 40 particles
        extra = {"level_pool": (4, 5, 8), **extra}
    return algorithm.Params(population_size=40, **extra)


def _started(algorithm, params, problem, seed, max_redraws, compiled):
    rng, counter = run_rng(seed, algorithm.name, problem.name), Counter()
    row_kernel = problem.row_kernel() if compiled else None
    state = start(algorithm, params, problem, rng, counter, max_redraws, row_kernel)
    return state, counter.computed, rng.bit_generator.state


def _same(x, y) -> bool:
    if isinstance(x, np.ndarray):
        return isinstance(y, np.ndarray) and np.array_equal(x, y)
    if isinstance(x, tuple):  # TPCSO's halves
        return isinstance(y, tuple) and len(x) == len(y) and all(map(_same, x, y))
    return x == y or (x != x and y != y)


def _same_state(a, b) -> None:
    for field in fields(a):
        assert _same(getattr(a, field.name), getattr(b, field.name)), field.name


def test_every_builtin_redraws_in_the_loop():
    assert sorted(REDRAWING) == sorted(ALGORITHMS)


@pytest.mark.parametrize("key", REDRAWING)
@pytest.mark.parametrize(("encoding", "seed", "max_redraws"),
                         [("spherical", 0, 1000), ("spherical", 4, 1000), ("cartesian", 0, 3)])
def test_the_loop_redraws_as_init_and_evaluate(key, encoding, seed, max_redraws):
    algorithm = ALGORITHMS[key]
    problem = _problem(encoding, "spso" if key == "spso" else "paper")
    params, looped_by = _params(algorithm), []

    def watched(*args):  # the algorithm's own redraws, each answer kept
        looped_by.append(algorithm.redraws(*args))
        return looped_by[-1]

    looped, looped_rows, looped_rng = _started(replace(algorithm, redraws=watched), params,
                                               problem, seed, max_redraws, True)
    told, told_rows, told_rng = _started(algorithm, params, problem, seed, max_redraws, False)
    _same_state(looped, told)
    assert looped_rows == told_rows and looped_rng == told_rng
    # the loop ran where the first population had no finite path, and only there
    assert [done is not None for done in looped_by] == ([True] if told_rows > 40 else [])
    if max_redraws == 3:  # every path infeasible: the fourth population is told
        assert told_rows == 4 * 40 and not np.isfinite(looped.best_f)
    else:
        assert np.isfinite(looped.best_f)


@pytest.mark.parametrize("key", REDRAWING)
def test_the_cases_above_do_redraw(key):
    # on e1's spherical paths seed 0 or 4 needs several populations (not one drawn, priced)
    algorithm = ALGORITHMS[key]
    problem = _problem("spherical", "spso" if key == "spso" else "paper")
    rows = [_started(algorithm, _params(algorithm), problem, seed, 1000, True)[1]
            for seed in (0, 4)]
    assert max(rows) >= 3 * 40


def test_uniform_velocities_are_drawn_between_the_redraws():
    pso = ALGORITHMS["pso"]
    problem = _problem("spherical")
    for velocity in ("uniform", "zero"):
        params = _params(pso, initial_velocity=velocity)
        looped, rows, state = _started(pso, params, problem, 0, 1000, True)
        told, told_rows, told_state = _started(pso, params, problem, 0, 1000, False)
        _same_state(looped, told)
        assert (rows, state) == (told_rows, told_state)


@pytest.mark.parametrize(("key", "draws"), [
    ("de", lambda params, dim: (params.population_size, 1, 0)),  # one output too many
    ("de", lambda params, dim: (params.population_size + 1, 0, 0)),  # one row too many
    ("de", lambda params, dim: (params.population_size, 0, 5)),  # a permutation too many
    ("pso", lambda params, dim: (params.population_size, 0, 0)),  # the velocities left out
    ("tpcso", lambda params, dim: (params.population_size, 0, 0)),  # the halves left out
    # the halves' permutation drawn as as many uniforms: the same words, not the buffer
    ("tpcso", lambda params, dim: (params.population_size, params.population_size, 0))])
def test_a_declaration_that_draws_otherwise_is_refused(key, draws):
    algorithm = ALGORITHMS[key]
    wrong, problem = replace(algorithm, redraws=box_redraws(draws)), _problem("spherical")
    with pytest.raises(ValueError, match=f"algorithm '{key}': redraws drew otherwise than init"):
        start(wrong, _params(algorithm), problem, run_rng(1, key, problem.name), Counter(),
              1000, problem.row_kernel())


def test_the_loop_declines_and_draws_nothing_where_it_cannot():
    de, problem = ALGORITHMS["de"], _problem("spherical")
    redraws, params = box_redraws(population_draws), _params(de)
    lower, upper = check_bounds(problem)
    name, args = problem.row_kernel()
    philox = np.random.Generator(np.random.Philox(0))
    assert redraws(params, lower, upper, philox, (name, args), 10) is None
    rng = np.random.default_rng(0)
    before = rng.bit_generator.state
    assert redraws(params, lower, upper, rng, ("facade", args), 10) is None
    # a box too wide for float64: the populations hold inf, the problem would refuse them
    huge = np.full(lower.shape, 1e308)
    assert redraws(params, -huge, huge, rng, (name, args), 10) is None
    assert rng.bit_generator.state == before


def test_the_loop_returns_every_population_s_costs():
    # the last population's costs are told; every population's are counted
    de, problem = ALGORITHMS["de"], _problem("spherical")
    params = _params(de)
    lower, upper = check_bounds(problem)
    rng = run_rng(1, "de", problem.name)
    costs, X, after = de.redraws(params, lower, upper, rng, problem.row_kernel(), 1001)
    # more populations than the loop's first allocation holds (8): its costs grew
    assert costs.shape[0] % 40 == 0 and costs.shape[0] > 8 * 40
    assert np.isfinite(costs[-40:]).any() and not np.isfinite(costs[:-40]).any()
    state, X0 = de.init(params, lower, upper, rng)
    assert np.array_equal(X0, X) and rng.bit_generator.state == after
    assert np.array_equal(problem.evaluate(X0), costs[-40:])
