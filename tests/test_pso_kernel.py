"""The compiled asynchronous PSO loop (algorithms/pso_kernel.py) against the speculative one.

Same seed, same numbers: ``run(..., row_kernels=True)`` must reproduce the speculative
batched update of ``algorithms/pso.py`` bit for bit (best, its vector, the whole curve and
the counted evaluations) on both cost variants and both encodings, with no row discarded.
"""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.runner import Budget, Counter, iterate, run, start
from uavbench.experiments.seeding import run_rng
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

SPSO, PSO = ALGORITHMS["spso"], ALGORITHMS["pso"]
LINEAGE = replace(PSO.Params(population_size=40), boundary="mirror",
                  gbest_update="asynchronous", initial_velocity="zero")


def _problem(name: str, cost: str, encoding: str, backend: str = "numba"):
    fields = {**read_config(name), "data_dir": None, "cost": cost, "encoding": encoding,
              "backend": backend}
    return build_problem(fields)


def _both_ways(algorithm, params, problem, seed: int):
    """The same 8-iteration run asked and told, then through the algorithm's sweep."""
    return tuple(run(algorithm, params, problem, Budget(iterations=8),
                     run_rng(seed, algorithm.name, problem.name), max_redraws=1000,
                     row_kernels=row_kernels) for row_kernels in (False, True))


@pytest.mark.parametrize("cost", ["spso", "paper"])
@pytest.mark.parametrize(("encoding", "algorithm", "params"), [
    ("spherical", SPSO, SPSO.Params(population_size=40)),
    ("cartesian", PSO, LINEAGE),
])
@pytest.mark.parametrize("seed", [0, 3])
def test_compiled_loop_equals_the_speculative_update(cost, encoding, algorithm, params, seed):
    speculative, compiled = _both_ways(algorithm, params, _problem("e1", cost, encoding), seed)
    assert compiled.best_f == speculative.best_f
    assert np.array_equal(compiled.best_x, speculative.best_x)
    assert compiled.curve.equals(speculative.curve)
    assert compiled.evaluations == speculative.evaluations
    assert compiled.evaluations_discarded == 0


@pytest.mark.parametrize(("size", "iterations", "seed"), [(128, 30, 1), (256, 40, 2),
                                                         (500, 40, 0), (500, 40, 1)])
def test_compiled_loop_equals_the_speculative_update_over_many_blocks(size, iterations, seed):
    # swarms of 4-16 blocks of 32: global bests found at every place in a block, its last
    # row included (the next block moves with that best; the first three runs here catch a
    # loop that kept the best of the block's start for the next block)
    problem = _problem("e1", "spso", "spherical")
    params = SPSO.Params(population_size=size)
    speculative, compiled = (run(SPSO, params, problem, Budget(iterations=iterations),
                                 run_rng(seed, "spso", problem.name), max_redraws=1000,
                                 row_kernels=row_kernels) for row_kernels in (False, True))
    assert compiled.best_f == speculative.best_f
    assert np.array_equal(compiled.best_x, speculative.best_x)
    assert compiled.curve.equals(speculative.curve)


def test_speculation_did_discard_there():
    # the comparison above is not vacuous: the speculative path discards on this problem
    problem = _problem("e1", "spso", "spherical")
    result = run(SPSO, SPSO.Params(population_size=40), problem, Budget(iterations=8),
                 run_rng(0, "spso", problem.name), max_redraws=1000)
    assert result.evaluations_discarded > 0


def test_the_runner_counts_every_compiled_row():
    problem = _problem("e1", "spso", "spherical")
    params, rng, counter = SPSO.Params(population_size=30), np.random.default_rng(1), Counter()
    state = start(SPSO, params, problem, rng, counter, max_redraws=1000)
    before = counter.computed
    state = iterate(SPSO, params, state, problem, rng, counter, problem.row_kernel())
    assert counter.computed - before == 30
    assert state.iteration == 1 and state.cursor == 0 and state.discarded == 0


def test_compiled_costs_are_the_problems_costs():
    problem = _problem("e1", "paper", "cartesian")
    params, rng = LINEAGE, np.random.default_rng(2)
    state = start(PSO, params, problem, rng, Counter(), max_redraws=1000)
    state, costs = PSO.sweep(params, state, rng, problem.row_kernel())
    assert np.array_equal(costs, problem.evaluate(state.X))


def test_no_kernel_no_sweep():
    # the numpy backend has no row kernel; another problem's kernel is declined
    assert _problem("e1", "spso", "cartesian", backend="numpy").row_kernel() is None
    problem = _problem("e1", "spso", "cartesian")
    params, rng = PSO.Params(population_size=10), np.random.default_rng(0)
    state = start(PSO, params, problem, rng, Counter())
    assert PSO.sweep(params, state, rng, ("another", ())) is None
    assert PSO.sweep(LINEAGE, state, rng, ("another", ())) is None


FWLPSO = ALGORITHMS["fwlpso"]


@pytest.mark.parametrize("cost", ["spso", "paper"])
@pytest.mark.parametrize(("encoding", "algorithm", "params"), [
    ("cartesian", PSO, PSO.Params(population_size=45)),
    ("spherical", PSO, replace(PSO.Params(population_size=33), boundary="mirror")),
    ("cartesian", FWLPSO, FWLPSO.Params(population_size=70, elite_count=4)),
    ("cartesian", FWLPSO, FWLPSO.Params(population_size=64, elite_count=5,
                                        elite_pool="finite", weiszfeld_start="previous")),
])
@pytest.mark.parametrize("seed", [0, 3])
def test_synchronous_sweep_equals_ask_and_tell(cost, encoding, algorithm, params, seed):
    """The blocked move-price-improve pass (``pso_kernel.sync_terrain_sweep``) gives ask/tell's
    numbers: populations of whole and partial blocks of 32, both PSO and FWL-PSO."""
    told, swept = _both_ways(algorithm, params, _problem("e1", cost, encoding), seed)
    assert swept.best_f == told.best_f
    assert np.array_equal(swept.best_x, told.best_x)
    assert swept.curve.equals(told.curve)
    assert swept.evaluations == told.evaluations


def test_synchronous_sweep_state_equals_tell():
    problem = _problem("e1", "spso", "cartesian")
    params = FWLPSO.Params(population_size=40, elite_count=3)
    rng = np.random.default_rng(4)
    first = start(FWLPSO, params, problem, rng, Counter(), max_redraws=1000)
    a, b = np.random.default_rng(9), np.random.default_rng(9)
    swept = told = first
    for _ in range(6):
        swept, costs = FWLPSO.sweep(params, swept, a, problem.row_kernel())
        asked, X = FWLPSO.ask(params, told, b)
        told = FWLPSO.tell(params, asked, X, problem.evaluate(X))
        assert np.array_equal(costs, problem.evaluate(X))
        for field in ("X", "V", "Xp", "Jp", "attractor", "best_x"):
            assert np.array_equal(getattr(swept, field), getattr(told, field)), field
        assert (swept.w, swept.best_f, swept.iteration) == (told.w, told.best_f, told.iteration)
    assert a.random() == b.random()  # the same draws were taken
    assert not np.array_equal(swept.X, first.X)  # the swarm moved: the comparison is not idle


def test_a_nan_from_the_row_kernel_is_refused():
    with pytest.raises(ValueError, match="NaN or -inf"):
        Counter().count(_problem("e1", "spso", "cartesian"), np.array([1.0, np.nan]), 2)


@pytest.mark.parametrize("boundary", ["clip", "mirror"])
def test_compiled_move_equals_the_numpy_reference(boundary):
    from uavbench.algorithms import pso

    params = replace(pso.Params(population_size=64), boundary=boundary)
    rng = np.random.default_rng(5)
    lower, upper = np.array([0.0, -1.0, 2.0]), np.array([1.0, 1.0, 2.5])
    state, X = pso.init(params, lower, upper, rng)
    state = pso.tell(params, state, X, rng.random(64))
    state = replace(state, w=1.7)  # large steps: many coordinates leave the box
    R1, R2 = rng.random(X.shape), rng.random(X.shape)
    for rows in (slice(None), slice(17, None)):
        V, Xn = pso.move(params, state, R1[rows], R2[rows], rows)
        V_ref, X_ref = pso.move_reference(params, state, R1[rows], R2[rows], rows)
        assert np.array_equal(V, V_ref) and np.array_equal(Xn, X_ref)
        assert np.array_equal(np.signbit(Xn), np.signbit(X_ref))
        assert ((Xn == lower) | (Xn == upper)).any()  # the bounds were exercised


def test_the_store_path_runs_spso_without_discarded_rows_and_the_same_numbers(tmp_path):
    """A stored SPSO run on a terrain scenario uses the compiled particle loop: 0 discarded,
    and best_f, best_x, evaluations equal to the speculative path's (the golden tier's)."""
    from hydra import compose, initialize_config_dir

    from uavbench.algorithms import ALGORITHMS
    from uavbench.experiments.runner import Budget, run
    from uavbench.experiments.seeding import run_rng
    from uavbench.experiments.specs import execute, make_specs
    from uavbench.paths import configs_dir
    from uavbench.problems import build_problem

    overrides = ["algorithm=spso", "problem=e1", "algorithm.params.population_size=60",
                 "budget.iterations=5", f"results_dir={tmp_path}"]
    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        (spec,) = make_specs(compose("config", overrides=overrides))
    row, _ = execute(spec)
    problem = build_problem(spec["problem"], spec["encoding"])
    algorithm = ALGORITHMS["spso"]
    speculative = run(algorithm, algorithm.Params(**spec["params"]), problem,
                      Budget(iterations=5), run_rng(0, "spso", "e1"), spec["max_redraws"])
    assert row["evaluations_discarded"] == 0 < speculative.evaluations_discarded
    assert row["best_f"] == speculative.best_f and row["evaluations"] == speculative.evaluations
    assert json.loads(row["best_x"]) == speculative.best_x.tolist()


def test_one_draw_of_r1_and_r2_is_two_draws():
    from uavbench.algorithms.pso import draw_pair

    a, b = np.random.default_rng(5), np.random.default_rng(5)
    R1, R2 = draw_pair(a, (7, 4))
    assert np.array_equal(R1, b.random((7, 4))) and np.array_equal(R2, b.random((7, 4)))
    assert a.random() == b.random()  # the generators stay in step


def test_compiled_personal_best_equals_the_numpy_reference():
    from uavbench.algorithms.base import improve_personal_best, improve_personal_best_reference

    rng = np.random.default_rng(0)
    for n, dim in ((1, 1), (5, 3), (64, 30)):
        Xp, X = rng.random((n, dim)), rng.random((n, dim))
        Jp = rng.choice([1.0, 2.0, np.inf], n)
        J = rng.choice([1.0, 2.0, np.inf], n)  # ties and infs: only a strict "<" replaces
        fast, slow = improve_personal_best(Xp, Jp, X, J), \
            improve_personal_best_reference(Xp, Jp, X, J)
        for a, b in zip(fast, slow, strict=True):
            assert a.dtype == b.dtype and np.array_equal(a, b)
        assert not np.shares_memory(fast[0], Xp) and not np.shares_memory(fast[0], X)
    rows = slice(2, 5)  # strided views, as the asynchronous tell passes
    Xp, Jp, X, J = rng.random((8, 3)), rng.random(8), rng.random((8, 3)), rng.random(8)
    assert all(np.array_equal(a, b) for a, b in zip(
        improve_personal_best(Xp[rows], Jp[rows], X[::2][:3], J[::2][:3]),
        improve_personal_best_reference(Xp[rows], Jp[rows], X[::2][:3], J[::2][:3]),
        strict=True))


@pytest.mark.parametrize("cost", ["paper", "spso"])
def test_price_until_prices_in_order_up_to_the_first_row_below_the_threshold(cost):
    from uavbench.problems.terrain.kernel import block_scratch, decode_rows, price_until

    problem, params = _problem("e1", cost, "spherical"), SPSO.Params(population_size=40)
    rng, counter = np.random.default_rng(4), Counter()
    state = start(SPSO, params, problem, rng, counter, max_redraws=1000)
    for _ in range(5):  # personal bests of a short run: a mix of feasible and infeasible
        state = iterate(SPSO, params, state, problem, rng, counter)
    X = np.ascontiguousarray(state.Xp[:20])
    costs = problem.evaluate(X)
    feasible = np.flatnonzero(np.isfinite(costs))
    assert feasible.size >= 3
    (spherical, origin, goal, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = problem.row_kernel()[1]
    x, y, z, out, work = block_scratch(problem.dim)
    decode_rows(X, x[:20], y[:20], z[:20], spherical, origin, goal, ncols, nrows, zlo, zhi,
                azimuth_from_y)
    for first in (0, int(feasible[1])):
        threshold = np.sort(costs[first:][np.isfinite(costs[first:])])[1]  # 2nd cheapest
        below = first + int(np.flatnonzero(costs[first:] < threshold)[0])
        stop = price_until(x[:20], y[:20], z[:20], out[:20], work, first, threshold, variant,
                           H, threats, zmin, zmax, cp)
        assert stop == below
        assert np.array_equal(out[first:stop + 1, 0], costs[first:stop + 1])
    # no threshold: every row priced, the row count returned
    assert price_until(x[:20], y[:20], z[:20], out[:20], work, 0, -np.inf, variant, H,
                       threats, zmin, zmax, cp) == 20
    assert np.array_equal(out[:20, 0], costs)
