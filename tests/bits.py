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
