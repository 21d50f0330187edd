"""DE's compiled inner loops (algorithms/de_kernel.py) against their numpy references."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from bits import twin_generators

from uavbench.algorithms import de


@pytest.mark.parametrize(("n", "k"), [(4, 3), (7, 3), (60, 3), (9, 2), (500, 3), (12, 5)])
def test_compiled_skipping_equals_the_reference(n, k):
    fast = [de.distinct_others(np.random.default_rng(s), n, k) for s in range(20)]
    slow = [de.distinct_others_reference(np.random.default_rng(s), n, k) for s in range(20)]
    for a, b in zip(fast, slow, strict=True):
        assert np.array_equal(a, b)
        assert (a != np.arange(n)[:, None]).all()  # never the target itself


@pytest.mark.parametrize("rows", [slice(None), slice(13, 40), slice(39, None)])
def test_compiled_trials_equal_the_reference(rows):
    rng = np.random.default_rng(3)
    n, dim = 40, 6
    lower, upper = np.full(dim, -1.0), np.linspace(0.0, 2.0, dim)
    X = lower + (upper - lower) * rng.random((n, dim))
    donors = de.distinct_others(rng, n, 3)
    scale = rng.uniform(0.2, 1.6, size=(n, dim))  # large steps: the clip is exercised
    cross = de.binomial_mask(rng, n, dim, 0.5)
    U = de.trial_vectors(X, rows, donors, scale, cross, lower, upper)
    ref = de.trial_vectors_reference(X, rows, donors, scale, cross, lower, upper)
    assert np.array_equal(U, ref) and np.array_equal(np.signbit(U), np.signbit(ref))
    assert ((U == lower) | (U == upper)).any()


def test_first_best_is_the_first_row_of_the_stable_order():
    from uavbench.algorithms.base import first_best, stable_order

    rng = np.random.default_rng(0)
    cases = [np.full(5, np.inf), np.array([3.0, 1.0, 1.0, np.inf, 1.0]),
             np.round(rng.random(200), 1), np.where(rng.random(50) < 0.7, np.inf, 2.0)]
    for f in cases:
        assert first_best(f) == stable_order(f)[0]


def test_compiled_trials_keep_numpy_signed_zeros_at_a_zero_bound():
    # np.maximum / np.minimum return the bound on a tie: -0.0 against a bound 0.0 gives 0.0
    rng = np.random.default_rng(7)
    n, dim = 30, 6
    lower, upper = np.array([0.0, -1.0, 0.0, -2.0, -0.0, -1.0]), \
        np.array([1.0, 0.0, 0.5, -0.0, 1.0, -0.0])
    for _ in range(50):
        X = lower + (upper - lower) * rng.random((n, dim))
        X[rng.random((n, dim)) < 0.3] = -0.0
        X[rng.random((n, dim)) < 0.2] = 0.0
        donors = de.distinct_others(rng, n, 3)
        scale = np.where(rng.random((n, dim)) < 0.3, 0.0, rng.uniform(0.2, 1.6, (n, dim)))
        cross = de.binomial_mask(rng, n, dim, 0.7)
        U = de.trial_vectors(X, slice(None), donors, scale, cross, lower, upper)
        ref = de.trial_vectors_reference(X, slice(None), donors, scale, cross, lower, upper)
        assert np.array_equal(U, ref) and np.array_equal(np.signbit(U), np.signbit(ref))


@pytest.mark.parametrize("strict", [True, False])
@pytest.mark.parametrize("in_place", [True, False])
@pytest.mark.parametrize(("n", "start"), [(500, 0), (500, 317), (500, 499), (4, 0), (9, 5)])
def test_compiled_settling_equals_the_reference(strict, in_place, n, start):
    rng = np.random.default_rng(n + start)
    dim = 5
    for rate in (0.0, 0.05, 0.5, 1.0):  # how many trials are accepted
        P, U = rng.random((n, dim)), rng.random((n - start, dim))
        J = np.round(rng.random(n), 2)
        J[rng.random(n) < 0.2] = np.inf
        better = rng.random(n - start) < rate
        f = np.where(better, J[start:] - 0.01, J[start:] + 0.01)
        tie = rng.random(n - start) < 0.1
        f[tie] = J[start:][tie]  # equal costs: "<" refuses, "<=" accepts
        f[rng.random(n - start) < 0.1] = np.inf
        donors = de.distinct_others(rng, n, 3) if in_place else None
        fast = de.settle(P, J, U, f, start, donors, strict)
        ref = de.settle_reference(P, J, U, f, start, donors, strict)
        assert np.array_equal(fast[0], ref[0]) and np.array_equal(fast[1], ref[1])
        assert fast[2:] == ref[2:] and fast[2] >= 1
        assert not np.shares_memory(fast[0], P) and not np.shares_memory(fast[1], J)


def test_compiled_trials_of_a_broadcast_scale_equal_the_reference():
    rng = np.random.default_rng(4)
    n, dim = 50, 7
    lower, upper = np.full(dim, -2.0), np.full(dim, 3.0)
    X = lower + (upper - lower) * rng.random((n, dim))
    donors = de.distinct_others(rng, n, 3)
    cross = de.binomial_mask(rng, n, dim, 0.9)
    for F in (0.5, 1.7):
        scale = np.broadcast_to(F, (n, dim))  # read-only, zero strides (ACVDEPSO's F)
        for rows in (slice(None), slice(20, 50)):
            U = de.trial_vectors(X, rows, donors, scale, cross, lower, upper)
            ref = de.trial_vectors_reference(X, rows, donors, scale, cross, lower, upper)
            assert np.array_equal(U, ref) and np.array_equal(np.signbit(U), np.signbit(ref))


@pytest.mark.parametrize("rate", [0.0, 0.2, 0.9, 1.0, np.float64(0.5), 1, "rows"])
@pytest.mark.parametrize(("n", "dim"), [(500, 30), (1, 1), (7, 3)])
def test_compiled_binomial_mask_equals_the_reference(rate, n, dim):
    if rate == "rows":  # a CR per row (SHADE's): the reference path
        rate = np.random.default_rng(0).random((n, 1))
    for seed in range(5):
        fast = de.binomial_mask(np.random.default_rng(seed), n, dim, rate)
        ref = de.binomial_mask_reference(np.random.default_rng(seed), n, dim, rate)
        assert fast.dtype == ref.dtype == np.bool_ and np.array_equal(fast, ref)
        rng = np.random.default_rng(seed)  # and the generator is left where it was
        de.binomial_mask(rng, n, dim, rate)
        again = np.random.default_rng(seed)
        de.binomial_mask_reference(again, n, dim, rate)
        assert rng.random() == again.random()


def _terrain(cost: str, threats: bool = False):
    """e1 without its threats by default: most random paths are feasible, so many trials
    are accepted and the in-place order matters (with them, hardly any trial is)."""
    from uavbench.problems import build_problem
    from uavbench.problems.terrain.scenario import read_config

    fields = {**read_config("e1"), "data_dir": None, "cost": cost, "encoding": "cartesian",
              "backend": "numba"}
    return build_problem(fields if threats else {**fields, "threats": []})


@pytest.mark.parametrize(("cost", "threats"), [("spso", False), ("paper", False),
                                               ("spso", True)])
@pytest.mark.parametrize(("n", "selection"), [(8, "strict"), (45, "strict"),
                                              (96, "non_strict"), (130, "strict")])
@pytest.mark.parametrize("seed", [0, 5])
def test_blocked_in_place_sweep_equals_the_speculative_generations(cost, threats, n,
                                                                   selection, seed):
    """``de.sweep`` (blocks of independent trials priced together, the others alone in their
    turn) gives the speculative ask/tell's numbers, curve included, with nothing discarded;
    small populations make most trials wait (their donors fall in their own block)."""
    from dataclasses import replace

    from uavbench.algorithms import ALGORITHMS
    from uavbench.experiments.runner import Budget, run
    from uavbench.experiments.seeding import run_rng

    algorithm, problem = ALGORITHMS["de"], _terrain(cost, threats)
    params = replace(algorithm.Params(population_size=n), selection=selection)

    def once(row_kernels: bool):
        return run(algorithm, params, problem, Budget(iterations=10),
                   run_rng(seed, "de", problem.name), max_redraws=1000, row_kernels=row_kernels)
    told, swept = once(False), once(True)
    assert swept.best_f == told.best_f and np.array_equal(swept.best_x, told.best_x)
    assert swept.curve.equals(told.curve) and swept.evaluations == told.evaluations
    assert swept.evaluations_discarded == 0
    if not threats:  # trials were accepted in place, and speculation had to discard
        assert told.curve["best"].iloc[-1] < told.curve["best"].iloc[1]
        assert n == 8 or told.evaluations_discarded > 0


@pytest.mark.parametrize("bits", [np.random.PCG64, np.random.Philox])
def test_the_sweep_state_is_the_sequential_loops(bits):
    # PCG64: the sweep's draws compiled on the generator's words; Philox: numpy's own
    from uavbench.algorithms import ALGORITHMS
    from uavbench.experiments.runner import Counter, start

    algorithm, problem = ALGORITHMS["de"], _terrain("spso")
    n = 70
    params = algorithm.Params(population_size=n)
    swept = start(algorithm, params, problem, np.random.default_rng(1), Counter(), 1000)
    X, J, accepted = swept.X.copy(), swept.fitness.copy(), 0
    a, b = np.random.Generator(bits(2)), np.random.Generator(bits(2))
    for _ in range(5):
        swept, costs = algorithm.sweep(params, swept, a, problem.row_kernel())
        # the sequential loop itself: target i against the population targets 0..i-1 left
        donors, scale, cross = de.draw_generation(params, n, problem.dim, b)
        for i in range(n):
            u = de.trial_vectors(X, slice(i, i + 1), donors, scale, cross, swept.lower,
                                 swept.upper)
            f = problem.evaluate(u)[0]
            assert f == costs[i]
            if f < J[i]:
                X[i], J[i], accepted = u[0], f, accepted + 1
        assert np.array_equal(swept.X, X) and np.array_equal(swept.fitness, J)
    assert accepted > 0 and swept.iteration == 5 and a.random() == b.random()


def test_generational_de_and_other_kernels_decline_the_sweep():
    from dataclasses import replace

    from uavbench.algorithms import ALGORITHMS
    from uavbench.experiments.runner import Counter, start

    algorithm, problem = ALGORITHMS["de"], _terrain("spso")
    params = algorithm.Params(population_size=10)
    state = start(algorithm, params, problem, np.random.default_rng(0), Counter())
    generational = replace(params, replacement="generational")
    assert algorithm.sweep(generational, state, np.random.default_rng(0),
                           problem.row_kernel()) is None
    assert algorithm.sweep(params, state, np.random.default_rng(0), ("another", ())) is None


@pytest.mark.parametrize("seed", range(12))
def test_a_generations_draws_made_compiled_are_numpys(seed):
    rng = np.random.default_rng(seed)
    n, dim = int(rng.integers(4, 300)), int(rng.integers(1, 40))
    params = replace(de.Params(), crossover_rate=float(rng.random()),
                     scale_min=float(rng.random()), scale_max=1.0 + float(rng.random()))
    fast, slow = twin_generators(seed)  # numpy's 32-bit cache full for odd seeds
    for a, b in zip(de.draw_generation(params, n, dim, fast),
                    de.draw_generation_numpy(params, n, dim, slow), strict=True):
        assert a.dtype == b.dtype and np.array_equal(a, b)
    assert fast.bit_generator.state == slow.bit_generator.state
