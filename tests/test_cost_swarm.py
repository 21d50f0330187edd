"""``kernel.cost_swarm``: the problem's one-call evaluate equals the two-step path it replaced."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.problems import build_problem
from uavbench.problems.terrain.kernel import BLOCK, fused_terms
from uavbench.problems.terrain.scenario import read_config


@pytest.mark.parametrize("encoding", ["cartesian", "spherical"])
@pytest.mark.parametrize("cost", ["spso", "paper"])
@pytest.mark.parametrize("name", ["e1", "e3"])
def test_one_call_evaluate_equals_paths_then_fused_terms(name, cost, encoding):
    problem = build_problem({**read_config(name), "cost": cost, "encoding": encoding})
    lower, upper = problem.bounds
    rng = np.random.default_rng(3)
    centre = lower + (upper - lower) * rng.random(problem.dim)
    X = np.vstack([lower + (upper - lower) * rng.random((200, problem.dim)),  # mostly inf
                   np.clip(centre + (upper - lower) * rng.normal(0, 0.02, (200, problem.dim)),
                           lower, upper)])
    assert X.shape[0] > 2 * BLOCK and X.shape[0] % BLOCK  # whole blocks and a partial one
    x, y, z = problem.paths(X)
    two_step = fused_terms(problem.cost, x, y, z, problem.dem, problem.scenario.threats,
                           problem.scenario.z_bounds, problem.cost_params, full=False)[:, 0]
    one_call = problem.evaluate(X)
    assert one_call.shape == (400,) and one_call.dtype == np.float64
    assert np.array_equal(one_call, two_step)  # bit for bit, +inf where infeasible
    assert np.array_equal(problem.evaluate(X[7]), one_call[7:8])  # one vector is one row
    assert problem.evaluate(X[:0]).shape == (0,)


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_one_call_evaluate_refuses_non_finite_candidates(bad):
    problem = build_problem(read_config("e1"))
    X = np.tile(problem.bounds[0], (3, 1))
    X[2, 4] = bad
    with pytest.raises(ValueError, match="non-finite"):
        problem.evaluate(X)


def test_one_call_evaluate_refuses_a_wrong_shape():
    problem = build_problem(read_config("e1"))
    with pytest.raises(ValueError, match=r"expected an array of shape \(N, 30\)"):
        problem.evaluate(np.zeros((2, 29)))
