"""GA's compiled passes (algorithms/ga_kernel.py) against their numpy references, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from bits import same_bits

from uavbench.algorithms import ga


def _weights(rng: np.random.Generator, n: int, kind: str) -> np.ndarray:
    if kind == "skewed":  # almost all the mass on a few rows, long flat runs elsewhere
        return ga.roulette_weights(np.sort(rng.random(n)), 0.02, 8.0)
    if kind == "zeros":   # infinite costs: zero weights, flat stretches of the cumsum
        f = np.where(rng.random(n) < 0.4, np.inf, np.round(rng.random(n), 1))
        return ga.roulette_weights(f, 1.0, 8.0)
    if kind == "uniform":
        return ga.roulette_weights(np.full(n, np.inf), -np.inf, 8.0)
    return ga.roulette_weights(np.sort(rng.random(n)) + 1.0, 2.0, 8.0)


@pytest.mark.parametrize("n", [1, 2, 3, 7, 500])
@pytest.mark.parametrize("kind", ["smooth", "skewed", "zeros", "uniform"])
def test_compiled_roulette_equals_the_reference(n, kind):
    rng = np.random.default_rng(n)
    for _ in range(20):
        P = _weights(rng, n, kind)
        r = rng.random(350)
        r[:4] = [0.0, 0.5, np.nextafter(1.0, 0.0), 1.0 - P[0]]  # the ends, an exact edge
        assert same_bits(ga.roulette_parents(P, r), ga.roulette_parents_reference(P, r))


def test_compiled_roulette_without_buckets_equals_the_reference():
    rng = np.random.default_rng(1)
    for P in (np.zeros(9), np.array([0.0, 0.0, 1e-320]), np.array([0.0, np.inf, 1.0])):
        r = rng.random(40)
        assert same_bits(ga.roulette_parents(P, r), ga.roulette_parents_reference(P, r))


def _generation(rng: np.random.Generator, n: int, dim: int, nc: int, nm: int, genes: int):
    lower = np.where(rng.random(dim) < 0.3, 0.0, -rng.random(dim))
    upper = lower + rng.random(dim) + 0.1
    X = lower + (upper - lower) * rng.random((n, dim))
    X[rng.random((n, dim)) < 0.05] = -0.0  # signed zeros on the lower bound 0
    parents = rng.integers(0, n, size=2 * (nc // 2))
    alpha = rng.uniform(-0.4, 1.4, size=(nc // 2, dim))
    mutant_of = rng.integers(0, n, size=nm)
    keys, normals = ga.mutation_draws(rng, nm, dim, genes)
    return X, parents, alpha, mutant_of, keys, normals, 0.5, lower, upper


@pytest.mark.parametrize(("n", "dim", "nc", "nm", "genes"),
                         [(500, 30, 350, 150, 3), (10, 4, 8, 3, 1), (6, 5, 0, 6, 5),
                          (6, 5, 6, 0, 2), (9, 3, 4, 5, 0), (40, 2, 20, 30, 2)])
def test_compiled_offspring_equal_the_reference(n, dim, nc, nm, genes):
    rng = np.random.default_rng(dim * 100 + genes)
    for _ in range(10):
        args = _generation(rng, n, dim, nc, nm, genes)
        fast, ref = ga.offspring(*args), ga.offspring_reference(*args)
        assert fast.shape == (2 * (nc // 2) + nm, dim) and same_bits(fast, ref)


def test_offspring_with_tied_keys_are_the_reference():
    rng = np.random.default_rng(5)
    X, parents, alpha, mutant_of, keys, normals, step, lower, upper = \
        _generation(rng, 50, 8, 20, 30, 3)
    keys = np.round(keys, 1)  # many ties, some among the three smallest
    keys[0] = 0.0             # a row of equal keys
    keys[1, :4] = np.inf      # infinite keys
    args = (X, parents, alpha, mutant_of, keys, normals, step, lower, upper)
    assert same_bits(ga.offspring(*args), ga.offspring_reference(*args))


def test_gaussian_mutation_is_mutate_of_its_draws():
    rng, again = np.random.default_rng(2), np.random.default_rng(2)
    X, sigma = np.random.default_rng(0).random((20, 6)), np.linspace(0.1, 0.6, 6)
    keys, normals = ga.mutation_draws(again, 20, 6, 2)
    assert same_bits(ga.gaussian_mutation(X, 2, sigma, rng), ga.mutate(X, keys, normals, sigma))


def _costs(rng: np.random.Generator, m: int, kind: str) -> np.ndarray:
    f = rng.random(m) * 10
    if kind == "ties":
        f = np.round(f)
    if kind in ("ties", "inf"):
        f[rng.random(m) < 0.3] = np.inf
    if kind == "zeros":
        f = np.where(rng.random(m) < 0.5, -0.0, 0.0)
    if kind == "allinf":
        f = np.full(m, np.inf)
    return f


@pytest.mark.parametrize("kind", ["plain", "ties", "inf", "zeros", "allinf"])
@pytest.mark.parametrize(("n", "m", "dim"), [(500, 500, 30), (5, 3, 2), (3, 9, 1), (1, 1, 4)])
def test_compiled_truncation_equals_the_reference(kind, n, m, dim):
    rng = np.random.default_rng(m)
    for _ in range(10):
        fitness = np.sort(_costs(rng, n, kind), kind="stable")
        f_new = _costs(rng, m, kind)
        X, Y = rng.random((n, dim)), rng.random((m, dim))
        fast, ref = ga.truncate(X, fitness, Y, f_new), ga.truncate_reference(X, fitness, Y, f_new)
        assert same_bits(fast[0], ref[0]) and same_bits(fast[1], ref[1]) and fast[2] == ref[2]


def test_truncation_of_an_unsorted_population_is_the_reference():
    rng = np.random.default_rng(0)
    fitness, f_new = np.array([3.0, 1.0, 2.0]), np.array([1.0, 0.5])
    X, Y = rng.random((3, 2)), rng.random((2, 2))
    fast, ref = ga.truncate(X, fitness, Y, f_new), ga.truncate_reference(X, fitness, Y, f_new)
    assert same_bits(fast[0], ref[0]) and same_bits(fast[1], ref[1]) and fast[2] == ref[2]


@pytest.mark.parametrize("fitness", [np.array([1.0, 2.0, np.inf]), np.full(3, np.inf),
                                     np.array([0.0, 0.0, 1.0])])
def test_roulette_weights_fast_path_equals_the_masked_one(fitness):
    rng = np.random.default_rng(0)
    for worst in (-np.inf, 0.0, 2.0, 1e-300):
        for pressure in (0.0, 8.0, 1e3):
            w = ga.roulette_weights(fitness, worst, pressure)
            finite = np.isfinite(fitness)
            ref = np.zeros(3)
            if np.isfinite(worst) and worst > 0:
                ref[finite] = [math.exp(v) for v in -pressure * fitness[finite] / worst]
            if not ref.sum() > 0:
                ref = finite.astype(np.float64) if finite.any() else np.ones(3)
            assert same_bits(w, ref / ref.sum())
    f = rng.random(500) * 100
    e = np.array([math.exp(v) for v in -8.0 * f / 100.0])  # the C library's exp
    assert same_bits(ga.roulette_weights(f, 100.0, 8.0), e / e.sum())


@pytest.mark.parametrize("kind", ["smooth", "inf", "allinf", "nonpositive"])
def test_roulette_select_equals_the_reference_wheel(kind):
    rng = np.random.default_rng(9)
    params = ga.Params()
    for _ in range(10):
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
        ref = ga.roulette_parents_reference(P, np.random.default_rng(seed).random(350))
        assert same_bits(picks, ref)
