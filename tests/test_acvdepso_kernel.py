"""ACVDEPSO's compiled passes (algorithms/acvdepso_kernel.py) against their numpy references."""

from __future__ import annotations

import numpy as np
import pytest
from bits import same_bits

from uavbench.algorithms import acvdepso


def _costs(rng: np.random.Generator, n: int) -> np.ndarray:
    f = np.round(rng.random(n) * 5, 1)  # ties
    f[rng.random(n) < 0.2] = np.inf
    return f


@pytest.mark.parametrize("move", [True, False])
@pytest.mark.parametrize(("n", "dim"), [(500, 30), (1, 3), (4, 1), (7, 2)])
def test_compiled_personal_bests_equal_the_reference(move, n, dim):
    rng = np.random.default_rng(n * dim)
    for _ in range(20):
        X, Y, Xp = rng.random((n, dim)), rng.random((n, dim)), rng.random((n, dim))
        Y[rng.random((n, dim)) < 0.1] = -0.0
        Jp, f = _costs(rng, n), _costs(rng, n)
        if rng.random() < 0.2:
            Jp[:] = np.inf
        fast = acvdepso.improve(X, Y, Xp, Jp, f, move)
        ref = acvdepso.improve_reference(X, Y, Xp, Jp, f, move)
        assert (fast[0] is None) == (ref[0] is None) == (not move)
        if move:
            assert same_bits(fast[0], ref[0]) and not np.shares_memory(fast[0], X)
        assert same_bits(fast[1], ref[1]) and same_bits(fast[2], ref[2]) and fast[3] == ref[3]
        assert not np.shares_memory(fast[1], Xp) and not np.shares_memory(fast[2], Jp)


def test_compiled_cauchy_step_equals_the_reference():
    rng = np.random.default_rng(0)
    dim = 9
    lower = np.array([0.0, -1.0, 1.0, -0.0, 0.0, -3.0, 0.0, -1.0, 2.0])
    upper = np.array([1.0, 0.0, 2.0, 1.0, 0.0, -0.0, 5.0, 1.0, 2.0])
    for scale in (0.0, 0.075, 0.1, 10.0):
        for _ in range(50):
            g = lower + (upper - lower) * rng.random(dim)
            g[rng.random(dim) < 0.3] = -0.0
            c = rng.standard_cauchy(dim)
            c[rng.random(dim) < 0.1] = -0.0
            c[rng.random(dim) < 0.05] = np.inf  # 0 inf = NaN at scale 0, as numpy gives
            fast = acvdepso.cauchy_step(g, scale, c, lower, upper)
            with np.errstate(invalid="ignore"):
                ref = acvdepso.cauchy_step_reference(g, scale, c, lower, upper)
            assert same_bits(fast, ref)
