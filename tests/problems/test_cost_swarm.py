"""``kernel.cost_swarm``: the problem's one-call evaluate equals the two-step path it replaced."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.algorithms import get_algorithm
from uavbench.experiments.runner import Budget, run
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


def test_the_kernels_read_a_float32_dem_only_where_it_holds_every_height_exactly():
    from uavbench.problems.terrain.kernel import compact_dem

    exact = np.array([[1.5, 250.25], [0.0, -3.0]])
    assert compact_dem(exact).dtype == np.float32
    assert np.array_equal(compact_dem(exact).astype(np.float64), exact)
    inexact = exact + np.array([[0.0, 0.0], [0.1, 0.0]])  # 0.1 has no float32 twin
    assert compact_dem(inexact).dtype == np.float64
    assert np.array_equal(compact_dem(inexact), inexact)


def test_a_shared_read_only_dem_is_converted_once_and_any_other_each_time():
    from uavbench.problems.terrain.kernel import compact_dem

    shared = np.array([[1.5, 250.25], [0.0, -3.0]])
    shared.setflags(write=False)
    first = compact_dem(shared)
    assert compact_dem(shared) is first and not first.flags.writeable
    writable = np.array([[1.5, 250.25], [0.0, -3.0]])
    before = compact_dem(writable)
    writable[0, 0] = 7.25  # a writable DEM may change between problems: no stale copy
    assert compact_dem(writable) is not before and compact_dem(writable)[0, 0] == 7.25
    view = shared[:, :1]  # a view of someone else's data is not trusted either
    assert compact_dem(view) is not compact_dem(view)
    # the loader's DEM is such a shared array: two problems on it read one compact copy
    a, b = build_problem(read_config("e1")), build_problem(read_config("e1"))
    assert a.row_kernel()[1][9] is b.row_kernel()[1][9]


@pytest.mark.parametrize("encoding", ["cartesian", "spherical"])
def test_a_float32_dem_prices_as_the_float64_one(encoding):
    problem = build_problem({**read_config("e1"), "encoding": encoding})
    from uavbench.problems.terrain.kernel import dem_pair

    args = problem._kernel_args()
    narrow, wide = args[9]  # the DEM pair: the embedded DEM's heights are float32 exactly
    assert narrow.dtype == np.float32 and narrow.size and not wide.size
    lower, upper = problem.bounds
    rng = np.random.default_rng(5)
    pso = get_algorithm("pso")  # a feasible path, and paths around it
    best = run(pso, pso.Params(population_size=60), problem, Budget(iterations=20), rng,
               max_redraws=100).best_x
    X = np.clip(best + (upper - lower) * rng.normal(0, 0.002, (300, problem.dim)), lower, upper)
    compact = problem.evaluate(X)
    wide = dem_pair(np.ascontiguousarray(problem.dem, dtype=np.float64))
    assert wide[1].dtype == np.float64 and not wide[0].size
    problem._args = args[:9] + (wide,) + args[10:]
    assert np.array_equal(problem.evaluate(X), compact)
    assert np.isfinite(compact).any()  # some rows priced through every term


def test_rows_finite_finds_any_non_finite_number_in_its_rows_only():
    from uavbench.problems.terrain.kernel import rows_finite

    X = np.arange(35.0).reshape(7, 5)
    assert rows_finite(X, 0, 7) and rows_finite(X, 3, 3)
    for bad in (np.nan, np.inf, -np.inf):
        for i, d in np.ndindex(X.shape):
            Y = X.copy()
            Y[i, d] = bad
            assert not rows_finite(Y, 0, 7)
            assert rows_finite(Y, 2, 5) == (not 2 <= i < 5), (bad, i, d)


@pytest.mark.parametrize("cost", ["spso", "paper"])
def test_fused_terms_price_each_row_alone_across_blocks(cost):
    problem = build_problem({**read_config("e1"), "cost": cost})
    lower, upper = problem.bounds
    rng = np.random.default_rng(8)
    centre = lower + (upper - lower) * rng.random(problem.dim)
    X = np.clip(centre + (upper - lower) * rng.normal(0, 0.03, (2 * BLOCK + 5, problem.dim)),
                lower, upper)
    x, y, z = problem.paths(X)
    args = (problem.dem, problem.scenario.threats, problem.scenario.z_bounds,
            problem.cost_params)
    together = fused_terms(problem.cost, x, y, z, *args, full=True)
    length = together[:, 1 if cost == "spso" else 2]  # J1 / F_tr: computed for every row
    assert np.isfinite(length).all() and len(np.unique(length)) == X.shape[0]
    for i in (0, BLOCK - 1, BLOCK, 2 * BLOCK + 4):
        alone = fused_terms(problem.cost, x[i:i + 1], y[i:i + 1], z[i:i + 1], *args, full=True)
        assert np.array_equal(alone[0], together[i]), i
