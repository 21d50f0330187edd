"""DE and GA operators on tiny hand-made populations, and their runs (algorithms/de.py, ga.py)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from bits import same_bits
from recording import Recording

from uavbench.algorithms import de, ga
from uavbench.algorithms.base import clip_to_box, uniform_in_box
from uavbench.experiments.runner import Budget, Counter, iterate, run, start
from uavbench.problems import Sphere

# ---- DE operators ------------------------------------------------------------------------


def test_de_mutation_and_crossover_by_hand() -> None:
    X = np.array([[0.0, 0.0], [1.0, 2.0], [3.0, 1.0], [2.0, 4.0], [4.0, 4.0]])
    donors = np.array([[1, 2, 3], [4, 0, 2]])          # targets 0 and 1
    scale = np.array([[0.5, 0.25], [0.5, 0.5]])
    cross = np.array([[True, False], [True, True]])
    lower, upper = np.zeros(2), np.full(2, 4.0)
    U = de.trial_vectors(X, slice(0, 2), donors, scale, cross, lower, upper)
    # target 0: y = x1 + beta o (x2 - x3) = [1 + 0.5 (1), 2 + 0.25 (-3)] = [1.5, 1.25];
    # only j = 0 crosses, j = 1 keeps the target's 0
    # target 1: y = x4 + 0.5 (x0 - x2) = [4 - 1.5, 4 - 0.5]; both coordinates cross
    np.testing.assert_array_equal(U, [[1.5, 0.0], [2.5, 3.5]])
    # the mutant is clipped to the box: x3 + 0.8 (x4 - x0) = [5.2, 7.2] -> [4, 4]
    U = de.trial_vectors(X, slice(0, 1), np.array([[3, 4, 0]]), np.full((1, 2), 0.8),
                         np.ones((1, 2), bool), lower, upper)
    np.testing.assert_array_equal(U, [[4.0, 4.0]])


def test_binomial_mask_forces_one_index() -> None:
    rng = np.random.default_rng(3)
    none = de.binomial_mask(rng, 50, 7, 0.0)
    np.testing.assert_array_equal(none.sum(axis=1), np.ones(50))   # j_rand only
    assert len(set(np.flatnonzero(none) % 7)) > 1                  # j_rand varies by row
    assert de.binomial_mask(rng, 5, 7, 1.0).all()
    rate = de.binomial_mask(rng, 4000, 10, 0.2).mean()
    assert abs(rate - (0.2 + 0.8 / 10)) < 0.01                     # CR plus the forced one


def test_distinct_others() -> None:
    rng = np.random.default_rng(0)
    D = de.distinct_others(rng, 4, 3)
    for i, row in enumerate(D):  # with n = 4 the three donors are exactly the other indices
        assert sorted(row) == sorted(set(range(4)) - {i})
    D = np.concatenate([de.distinct_others(rng, 6, 3) for _ in range(2000)])
    rows = np.tile(np.arange(6), 2000)
    S = np.sort(D, axis=1)
    assert (D != rows[:, None]).all() and (S[:, :-1] != S[:, 1:]).all()
    # every (target, donor slot) sees the 5 other indices about equally often
    counts = np.array([[np.sum(D[rows == i, s] == j) for j in range(6)] for i in range(6)
                       for s in range(3)])
    assert counts[counts > 0].min() > 330 and counts.max() < 470   # expected 400 each


def test_exact_prefix() -> None:
    donors = np.array([[3, 4, 5], [2, 3, 4], [1, 5, 6], [0, 1, 2], [5, 6, 0],
                       [0, 1, 2], [1, 2, 3]])
    none = np.zeros(7, dtype=bool)
    assert de.exact_prefix(donors, 0, none) == 7        # nothing replaced: all exact
    one = none.copy()
    one[1] = True                                       # target 1 replaced in place ...
    assert de.exact_prefix(donors, 0, one) == 2         # ... target 2 reads it: cut there
    assert de.exact_prefix(donors, 2, one[2:]) == 5     # from 2: none of 2..6 replaced
    three = none.copy()
    three[3] = True
    assert de.exact_prefix(donors, 3, three[3:]) == 3   # target 6 reads 3 (3, 4, 5 kept)
    assert de.exact_prefix(donors, 4, none[4:]) == 3


def test_first_best_is_the_first_row_of_the_stable_order() -> None:
    # settle's best kept trial: np.argmin's first least row, all-inf giving row 0
    from uavbench.algorithms.base import first_best, stable_order

    rng = np.random.default_rng(0)
    cases = [np.full(5, np.inf), np.array([3.0, 1.0, 1.0, np.inf, 1.0]),
             np.round(rng.random(200), 1), np.where(rng.random(50) < 0.7, np.inf, 2.0)]
    for f in cases:
        assert first_best(f) == stable_order(f)[0]


def _de_state(X: np.ndarray, fitness: np.ndarray) -> de.State:
    lower, upper = np.full(2, -10.0), np.full(2, 10.0)
    return de.State(lower=lower, upper=upper, X=X, fitness=fitness, best_x=X[0],
                    best_f=float(fitness[0]), initialised=True, pending=slice(0, 3), cursor=0)


@pytest.mark.parametrize("selection, rows, costs", [
    ("strict", [[0, 0], [8, 8], [2, 2]], [1.0, 1.5, 3.0]),       # an equal trial is refused
    ("non_strict", [[9, 9], [8, 8], [2, 2]], [1.0, 1.5, 3.0]),   # ... and accepted with "<="
])
def test_de_selection(selection: str, rows: list, costs: list) -> None:
    params = de.Params(population_size=4, selection=selection)
    state = _de_state(np.array([[0.0, 0], [1, 1], [2, 2]]), np.array([1.0, 2.0, 3.0]))
    trials = np.array([[9.0, 9], [8, 8], [7, 7]])
    state = de.tell(params, state, trials, np.array([1.0, 1.5, 4.0]))
    np.testing.assert_array_equal(state.X, rows)
    np.testing.assert_array_equal(state.fitness, costs)
    # best only on "<"
    assert de.ALGORITHM.best(state)[1] == 1.0 and state.best_x.tolist() == [0, 0]
    assert state.iteration == 1 and state.cursor == 0 and state.donors is None


def _reference_de(params: de.Params, problem: Sphere, generations: int,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The YPEA107 particle-by-particle loop, with the same draws as the batched code."""
    lower, upper = problem.bounds
    n, dim = params.population_size, problem.dim
    X = uniform_in_box(rng, lower, upper, n)
    f = problem.evaluate(X)
    for _ in range(generations):
        donors, scale, cross = de.draw_generation(params, n, dim, rng)
        for i in range(n):
            a, b, c = donors[i]
            y = clip_to_box(X[a] + scale[i] * (X[b] - X[c]), lower, upper)
            u = np.where(cross[i], y, X[i])
            fu = problem.evaluate(u[None, :])[0]
            if fu < f[i]:
                X[i], f[i] = u, fu
    return X, f


@pytest.mark.parametrize("batching", ["exact", "speculative"])
def test_de_chunked_in_place_equals_sequential_loop(batching) -> None:
    problem = Recording(Sphere(dim=4, shift=3.0))
    params = de.Params(population_size=12, batching=batching)
    rng, counter = np.random.default_rng(11), Counter()
    state = start(de.ALGORITHM, params, problem, rng, counter)
    for _ in range(15):
        state = iterate(de.ALGORITHM, params, state, problem, rng, counter)
    X, f = _reference_de(params, Sphere(dim=4, shift=3.0), 15, np.random.default_rng(11))
    np.testing.assert_array_equal(state.X, X)
    np.testing.assert_array_equal(state.fitness, f)
    assert counter.computed - state.discarded == 12 * 16  # exactly N per generation
    assert problem.calls > 16  # more than one ask a generation
    if batching == "exact":
        assert state.discarded == 0  # every row asked was counted
    else:
        assert state.discarded > 0  # the speculation was cut, and re-asked
    # generational replacement is a different algorithm on the same draws
    params_g = replace(params, replacement="generational")
    rng = np.random.default_rng(11)
    state_g = start(de.ALGORITHM, params_g, Sphere(dim=4, shift=3.0), rng, Counter())
    for _ in range(15):
        state_g = iterate(de.ALGORITHM, params_g, state_g, Sphere(dim=4, shift=3.0), rng,
                          Counter())
    assert not np.array_equal(state_g.X, X)


def test_de_params_refused() -> None:
    with pytest.raises(ValueError, match=r"de.replacement.*in_place"):
        de.Params(replacement="sync")
    with pytest.raises(ValueError, match=r"de.scale_min"):
        de.Params(scale_min=0.9, scale_max=0.8)
    with pytest.raises(ValueError, match=r"de.population_size"):
        de.Params(population_size=3)


# ---- GA operators ------------------------------------------------------------------------


def test_ga_blend_crossover_by_hand() -> None:
    x1, x2 = np.array([[0.0, 2.0]]), np.array([[4.0, 6.0]])
    children = ga.blend_crossover(x1, x2, np.array([[0.25, -0.4]]))
    # alpha o x1 + (1 - alpha) o x2 = [3, -0.8 + 8.4]
    # alpha o x2 + (1 - alpha) o x1 = [1, -2.4 + 2.8]
    np.testing.assert_allclose(children, [[3.0, 7.6], [1.0, 0.4]], rtol=0, atol=1e-12)


@pytest.mark.parametrize("mu, genes", [(0.1, 1), (0.25, 3), (1.0, 10)])
def test_ga_mutation_changes_ceil_mu_d_genes(mu: float, genes: int) -> None:
    rng = np.random.default_rng(2)
    X = np.zeros((200, 10))
    sigma = np.arange(1.0, 11.0)
    k = int(np.ceil(mu * 10))
    assert k == genes
    Y = ga.gaussian_mutation(X, k, sigma, rng)
    np.testing.assert_array_equal((Y != 0).sum(axis=1), np.full(200, genes))
    if genes == 10:  # coordinate j's step has standard deviation sigma_j
        np.testing.assert_allclose(Y.std(axis=0) / sigma, np.ones(10), atol=0.2)


def test_ga_roulette_weights_and_inf_guard() -> None:
    w = ga.roulette_weights(np.array([1.0, 2.0, np.inf]), 2.0, 8.0)
    e4, e8 = np.exp(-4.0), np.exp(-8.0)
    np.testing.assert_allclose(w, [e4 / (e4 + e8), e8 / (e4 + e8), 0.0], rtol=1e-14)
    np.testing.assert_array_equal(ga.roulette_weights(np.full(4, np.inf), -np.inf, 8.0),
                                  np.full(4, 0.25))              # no finite cost: uniform
    np.testing.assert_array_equal(ga.roulette_weights(np.array([0.0, 0.0, np.inf]), 0.0, 8.0),
                                  [0.5, 0.5, 0.0])               # J_worst = 0: uniform finite
    assert ga.running_worst(5.0, np.array([1.0, np.inf, 7.0])) == 7.0
    assert ga.running_worst(5.0, np.array([1.0, np.inf])) == 5.0  # a running maximum
    assert ga.running_worst(-np.inf, np.array([np.inf])) == -np.inf
    params = ga.Params(population_size=3)
    picks = ga.select(params, np.array([1.0, np.inf, np.inf]), 1.0, 500,
                      np.random.default_rng(0))
    assert (picks == 0).all()                                    # weight 0 is never drawn
    picks = ga.select(params, np.full(3, np.inf), -np.inf, 3000, np.random.default_rng(0))
    assert np.bincount(picks, minlength=3).min() > 900


def test_ga_roulette_weights_by_the_masked_rule() -> None:
    # P_i ~ exp(-beta J_i / J_worst) by the C library's exp, 0 for J_i = inf, uniform over
    # the finite costs where no weight is positive (J_worst <= 0, beta = 0 on all-inf, ...)
    for fitness in (np.array([1.0, 2.0, np.inf]), np.full(3, np.inf), np.array([0.0, 0.0, 1.0])):
        for worst in (-np.inf, 0.0, 2.0, 1e-300):
            for pressure in (0.0, 8.0, 1e3):
                finite = np.isfinite(fitness)
                ref = np.zeros(3)
                if np.isfinite(worst) and worst > 0:
                    ref[finite] = [math.exp(v) for v in -pressure * fitness[finite] / worst]
                if not ref.sum() > 0:
                    ref = finite.astype(np.float64) if finite.any() else np.ones(3)
                assert same_bits(ga.roulette_weights(fitness, worst, pressure), ref / ref.sum())
    f = np.random.default_rng(0).random(500) * 100
    e = np.array([math.exp(v) for v in -8.0 * f / 100.0])
    assert same_bits(ga.roulette_weights(f, 100.0, 8.0), e / e.sum())


def test_ga_exp_each_is_the_c_library_exp() -> None:
    x = np.concatenate([(np.random.default_rng(1).random(1000) - 0.8) * 900,
                        [-np.inf, -0.0, 0.0, 709.0, 710.0, np.inf]])
    expected = [math.exp(v) if v < 709.8 else math.inf for v in x.tolist()]
    assert same_bits(ga.exp_each(x), np.array(expected))      # an overflow is inf, no error
    assert ga.exp_each(np.array([-np.inf]))[0] == 0.0          # an infinite cost weighs 0


def test_ga_roulette_parents_by_hand() -> None:
    P = np.array([0.25, 0.0, 0.5, 0.25])                       # cumsum 0.25, 0.25, 0.75, 1
    r = np.array([0.0, 0.75, 0.74, 0.5, 0.25, np.nextafter(1.0, 0.0)])
    # (1 - r) = 1, 0.25, 0.26, 0.5, 0.75, ~0: the first i with cumsum_i >= (1 - r) sum(P)
    expected = [3, 0, 2, 2, 2, 0]
    np.testing.assert_array_equal(ga.roulette_parents(P, r), expected)
    np.testing.assert_array_equal(ga.roulette_parents(4.0 * P, r), expected)  # unnormalised
    np.testing.assert_array_equal(ga.roulette_parents(np.ones(1), r), np.zeros(6))


def _wheel(P: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The roulette wheel one spin at a time: the first i with cumsum(P)_i >= (1 - r) sum."""
    c = np.cumsum(P)
    return np.array([next((i for i in range(len(P)) if c[i] >= (1.0 - u) * c[-1]),
                          len(P) - 1) for u in r])


@pytest.mark.parametrize("kind", ["smooth", "inf", "allinf", "nonpositive"])
def test_ga_roulette_select_spins_the_wheel_on_the_generator(kind: str) -> None:
    rng = np.random.default_rng(9)
    params = ga.Params()
    for _ in range(5):
        fitness = np.sort(rng.random(500)) * 100 + 1.0
        worst = float(fitness[-1])
        if kind == "inf":
            fitness[400:] = np.inf
        if kind == "allinf":
            fitness[:], worst = np.inf, -np.inf
        if kind == "nonpositive":
            fitness, worst = fitness - 200.0, -99.0
        seed = int(rng.integers(1 << 30))
        picks = ga.select(params, fitness, worst, 350, np.random.default_rng(seed))
        P = ga.roulette_weights(fitness, worst, params.selection_pressure)
        np.testing.assert_array_equal(picks, _wheel(P, np.random.default_rng(seed).random(350)))


def test_ga_mutate_and_offspring_by_hand() -> None:
    # the genes of the smallest keys, in key order, get sigma_j times the row's normals
    keys, normals = np.array([[0.5, 0.1, 0.9, 0.3]]), np.array([[2.0, -1.0]])
    sigma = np.array([1.0, 2.0, 3.0, 4.0])
    np.testing.assert_array_equal(ga.mutate(np.ones((1, 4)), keys, normals, sigma),
                                  [[1.0, 5.0, 1.0, -3.0]])
    # children of (x0, x1), then the mutant of x1, clipped to [0, 7]^2 (sigma = 0.5 * 7)
    X = np.array([[0.0, 2.0], [4.0, 6.0]])
    Y = ga.offspring(X, np.array([0, 1]), np.array([[0.25, -0.4]]), np.array([1]),
                     np.array([[0.2, 0.1]]), np.array([[1.0]]), 0.5, np.zeros(2),
                     np.full(2, 7.0))
    np.testing.assert_allclose(Y, [[3.0, 7.0], [1.0, 0.4], [4.0, 7.0]], rtol=0, atol=1e-12)


def test_ga_gaussian_mutation_is_mutate_of_its_draws() -> None:
    rng, again = np.random.default_rng(2), np.random.default_rng(2)
    X, sigma = np.random.default_rng(0).random((20, 6)), np.linspace(0.1, 0.6, 6)
    keys, normals = ga.mutation_draws(again, 20, 6, 2)   # sort keys (20, 6), then N(0, 1)
    assert same_bits(ga.gaussian_mutation(X, 2, sigma, rng), ga.mutate(X, keys, normals, sigma))
    twin = np.random.default_rng(2)
    assert same_bits(keys, twin.random((20, 6))) and same_bits(normals,
                                                               twin.standard_normal((20, 2)))


def test_ga_offspring_counts() -> None:
    assert ga.offspring_counts(ga.Params()) == (350, 150)
    assert ga.offspring_counts(ga.Params(population_size=10)) == (8, 3)  # 2 round(3.5)


def test_ga_truncation_keeps_best_parents_first() -> None:
    params = ga.Params(population_size=3)
    X = np.array([[1.0], [5.0], [7.0]])
    state = ga.State(lower=np.zeros(1), upper=np.full(1, 10.0), X=X,
                     fitness=np.array([1.0, 5.0, 7.0]), worst=7.0, initialised=True,
                     best_x=X[0], best_f=1.0)
    state = ga.tell(params, state, np.array([[5.5], [9.0], [0.5]]),
                    np.array([5.0, np.inf, 12.0]))
    # merged (1, 5, 7 | 5, inf, 12) -> stable sort keeps 1, 5 (parent), 5 (child)
    np.testing.assert_array_equal(state.X[:, 0], [1.0, 5.0, 5.5])
    np.testing.assert_array_equal(state.fitness, [1.0, 5.0, 5.0])
    assert state.worst == 12.0 and state.iteration == 1          # worst finite of the merge
    assert ga.ALGORITHM.best(state) == (state.X[0], 1.0)


# ---- runs: evaluation counts, determinism, bounds, convergence, infeasible starts ---------

CASES = {
    "de": (de.ALGORITHM, {}),
    "de_generational": (de.ALGORITHM, {"replacement": "generational"}),
    "ga": (ga.ALGORITHM, {}),
    "ga_tournament": (ga.ALGORITHM, {"selection": "tournament"}),
}


@pytest.mark.parametrize("name", ["de", "ga"])
def test_evaluation_counts_at_paper_settings(name: str) -> None:
    algorithm, _ = CASES[name]
    result = run(algorithm, algorithm.Params(), Sphere(dim=30), Budget(150),
                 np.random.default_rng(0))
    assert result.evaluations == 75_500 and result.iterations == 150
    np.testing.assert_array_equal(np.diff(result.curve["evaluations"]), np.full(150, 500))
    assert result.evaluations_discarded == 0 or name == "de"   # DE's in-place speculation


def test_distinct_others_shifts_each_draw_past_the_taken_indices_in_order() -> None:
    # the vectorised draw against the rule row by row: value j from the n - 1 - j left,
    # shifted past i and the earlier donors, smallest first
    n, k = 9, 3
    rng, reference = np.random.default_rng(8), np.random.default_rng(8)
    for _ in range(20):
        found = de.distinct_others(rng, n, k)
        raw = [reference.integers(0, n - 1 - j, size=n) for j in range(k)]
        for i in range(n):
            taken = [i]
            for j in range(k):
                value = int(raw[j][i])
                for index in sorted(taken):
                    value += value >= index
                taken.append(value)
            assert found[i].tolist() == taken[1:]
    assert rng.bit_generator.state == reference.bit_generator.state
