"""The compiled half of the draws' self-check (``numerics.draws.draws_agree``)."""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def probe(rng):
    """``numerics.draws.numpy_draws``' block, drawn inside ``@njit`` from ``rng``."""
    block = (rng.random((2, 3, 7)), rng.integers(0, 497, size=9), rng.standard_normal(9),
             rng.standard_cauchy(5))
    # numpy's normal(means, 0.1) drawn as SHADE's kernel draws it: means + 0.1 z
    return (*block, np.arange(7) * 0.125 + 0.1 * rng.standard_normal(7))
