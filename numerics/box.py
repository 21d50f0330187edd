"""The runner's box test of a population, compiled: ``inside(X, lower, upper)``.

The same verdict as ``(X >= lower).all() and (X <= upper).all()`` (NaN fails both
comparisons, so a NaN is outside), in one pass without temporaries: the runner tests every
population an optimizer asks, and for the small populations of CMA-ES or of L-SHADE's last
generations the four numpy calls of the test cost more than pricing the rows.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def inside(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """Whether every X[i, d] lies in [lower[d], upper[d]] (False for NaN), X (n, D) float64."""
    for i in range(X.shape[0]):
        ok = True
        for d in range(X.shape[1]):  # branch-free within a row: the comparisons vectorise
            x = X[i, d]
            ok &= (x >= lower[d]) & (x <= upper[d])
        if not ok:
            return False
    return True
