"""The compiled half of the draws' self-check (``numerics.draws.draws_agree``)."""

from __future__ import annotations

from numba import njit


@njit(cache=True)
def probe(rng):
    """``numerics.draws.numpy_draws``' block, drawn inside ``@njit`` from ``rng``."""
    return (rng.random((2, 3, 7)), rng.integers(0, 497, size=9), rng.standard_normal(9),
            rng.standard_cauchy(5))
