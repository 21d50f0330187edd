"""Bit-for-bit equality, shared by the tests of the compiled kernels against their references."""

from __future__ import annotations

import numpy as np

# the float64 values where numpy's and a loop's rules part first (signed zeros, NaN, extremes)
SPECIAL = [-np.inf, -1e308, -1.0, -0.0, 0.0, 5e-324, 1.0, 1e308, np.inf, np.nan]


def same_bits(a, b) -> bool:
    """Equal dtypes, shapes and values, NaN where NaN and the same sign bits (+0 is not -0)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind != "f":
        return bool(np.array_equal(a, b))
    return bool(np.array_equal(a, b, equal_nan=True)
                and np.array_equal(np.signbit(a), np.signbit(b)))


def swarm_arrays(rng: np.random.Generator, n: int, dim: int, ties: bool, infs: bool,
                 tie_levels: int) -> tuple[np.ndarray, ...]:
    """lower, upper, X, V, fitness of a random swarm in [-2, 3]^dim for the swarm kernels'
    tests: integer costs in [0, tie_levels) with ``ties``, about 30 % +inf with ``infs``."""
    lower, upper = np.full(dim, -2.0), np.full(dim, 3.0)
    X = lower + (upper - lower) * rng.random((n, dim))
    V = rng.normal(size=(n, dim))
    fitness = rng.integers(0, tie_levels, n).astype(float) if ties else rng.random(n)
    if infs:
        fitness[rng.random(n) < 0.3] = np.inf
    return lower, upper, X, V, fitness


def special_coordinates(rng: np.random.Generator, X: np.ndarray, V: np.ndarray, seed: int,
                        count: int = 40) -> tuple[np.ndarray, ...]:
    """Copies of X and V with ``count`` SPECIAL values each, and a box (lower, upper) of
    SPECIAL bounds, one of them NaN for odd ``seed``: the inputs of the non-finite tests."""
    X, V = X.copy(), V.copy()
    dim = X.shape[1]
    X.flat[rng.integers(0, X.size, count)] = rng.choice(SPECIAL, count)
    V.flat[rng.integers(0, V.size, count)] = rng.choice(SPECIAL, count)
    lower, upper = np.array(rng.choice(SPECIAL[:6], dim)), np.array(rng.choice(SPECIAL[4:9], dim))
    if seed % 2:  # a NaN bound
        (lower if seed % 4 == 1 else upper)[int(rng.integers(0, dim))] = np.nan
    return X, V, lower, upper


def twin_generators(seed: int,
                    cached: int | None = None) -> tuple[np.random.Generator, np.random.Generator]:
    """Two PCG64 generators in one state, for the tests of draws made compiled against
    numpy's own: numpy's 32-bit cache full (one 32-bit draw made) when ``cached`` is 1,
    by default for odd seeds."""
    one, two = np.random.default_rng(seed), np.random.default_rng(seed)
    for rng in (one, two):
        rng.integers(0, 9, size=seed % 2 if cached is None else cached)
    return one, two
