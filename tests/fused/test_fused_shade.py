"""L-SHADE's and jSO's fused loop on the terrain problem (``fused.terrain_shade``) against
their ask/tell, state for state: the kernels tier (``-m kernels``). The runs' numbers
(best, trace, evaluations, rng) are checked for every FUSED entry in test_fused.py."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS, build_params, lshade
from uavbench.experiments import runner
from uavbench.experiments.runner import Budget, run
from uavbench.fused import terrain_shade
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

pytestmark = pytest.mark.kernels

STATE_FIELDS = ("X", "fitness", "archive", "memory_f", "memory_cr", "cr_terminal", "slot",
                "evaluations", "iteration", "best_x", "best_f", "F", "CR", "deletion_keys")


def _problem(encoding: str = "spherical", **extra):
    return build_problem({**read_config("e1"), "data_dir": None, "encoding": encoding,
                          "cost": "spso", **extra})


def _told(key, params, problem, seed):
    """The state after the first population is told, and the generator after it."""
    rng = np.random.default_rng(seed)
    lower, upper = (np.asarray(b, dtype=float) for b in problem.bounds)
    state, X = ALGORITHMS[key].init(params, lower, upper, rng)
    return ALGORITHMS[key].tell(params, state, X, problem.evaluate(X)), rng


@pytest.mark.parametrize(("key", "budget"), [
    ("lshade", {"iterations": 30}), ("jso", {"iterations": 30}),
    ("lshade", {"max_evaluations": 900}), ("jso", {"max_evaluations": 900}),
])
def test_the_loop_leaves_the_state_ask_and_tell_leave(key, budget):
    # 30 generations (LPSR to N_min) in one call, against 30 asks and tells
    problem = _problem()
    params = build_params(key, {"population_size": 40, **budget})
    algorithm = ALGORITHMS[key]
    state, rng = _told(key, params, problem, 7)
    loop_state, loop_rng = _told(key, params, problem, 7)
    costs, rows = [], []
    for _ in range(30):
        state, X = algorithm.ask(params, state, rng)
        f = problem.evaluate(X)
        costs.append(f)
        rows.append(X.shape[0])
        state = algorithm.tell(params, state, X, f)
    loop = terrain_shade.lshade_iterations if key == "lshade" else terrain_shade.jso_iterations
    loop_state, loop_costs, loop_rows, bests = loop(params, loop_state, loop_rng, problem, 30,
                                                    None)
    assert state.X.shape[0] < 40 and state.archive.shape[0] > 0  # shrunk, archived
    for name in STATE_FIELDS:
        ours, told = getattr(loop_state, name), getattr(state, name)
        assert np.array_equal(ours, told) if isinstance(told, np.ndarray) else ours == told, name
    assert np.array_equal(loop_costs, np.concatenate(costs))
    assert loop_rows.tolist() == rows
    assert bests[-1] == state.best_f
    assert loop_rng.bit_generator.state == rng.bit_generator.state


def test_the_plan_stops_at_the_generation_that_reaches_the_evaluations():
    problem = _problem()
    params = build_params("lshade", {"population_size": 40, "max_evaluations": 500})
    state, _ = _told("lshade", params, problem, 1)
    rows = terrain_shade.plan(lshade, params, state, 100, 170)[0]
    assert rows.sum() >= 170 and rows[:-1].sum() < 170
    assert rows[0] == 40 and (np.diff(rows) <= 0).all()


@pytest.mark.parametrize("key", ["lshade", "jso"])
def test_chunks_and_an_evaluation_budget_give_the_generic_run(monkeypatch, key):
    monkeypatch.setattr(runner, "FUSED_CHUNK", 3)
    problem = _problem("cartesian")
    params = build_params(key, {"population_size": 30})
    out = []
    for fused in (False, True):
        rng = np.random.default_rng(2)
        result = run(ALGORITHMS[key], params, problem, Budget(iterations=None,
                                                               evaluations=777), rng,
                     max_redraws=1000, fused=fused)
        out.append((result, rng.bit_generator.state))
    (told, told_rng), (looped, looped_rng) = out
    assert looped.best_f == told.best_f and np.array_equal(looped.best_x, told.best_x)
    assert looped.trace["best"].tolist() == told.trace["best"].tolist()
    assert looped.trace["evaluations"].tolist() == told.trace["evaluations"].tolist()
    assert looped_rng == told_rng


def test_the_loop_declines_mid_generation_and_on_the_numpy_cost():
    problem = _problem()
    params = build_params("jso", {"population_size": 20, "iterations": 10})
    state, rng = _told("jso", params, problem, 3)
    asked, _ = ALGORITHMS["jso"].ask(params, state, rng)
    assert terrain_shade.jso_iterations(params, asked, rng, problem, 5, None) is None
    numpy_cost = _problem(backend="numpy")
    assert terrain_shade.jso_iterations(params, state, rng, numpy_cost, 5, None) is None
