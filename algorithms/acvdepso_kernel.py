"""Compiled passes of ACVDEPSO (``algorithms/acvdepso.py``), one pass each, no temporaries.

Each is tested bit for bit against the readable numpy reference it replaces
(``acvdepso.improve_reference``, ``acvdepso.cauchy_step_reference``): the same float
operations in the same order (``g + lambda (X_U - X_L) o c`` as ``g + ((lambda (X_U - X_L))
c)``; ``np.minimum(np.maximum(y, lo), hi)`` as two selects that return the bound on a tie,
-0.0 vs 0.0 included), and the random numbers drawn by the caller with numpy.
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.numpy_float import np_clip
from uavbench.jit import njit


@njit(cache=True)
def improve_kernel(X, Y, Xp, Jp, f, move):
    """Personal bests on strict improvement f < J_p (eq. 19); with ``move`` the improved
    rows of the positions X follow (the DE move). Returns (X or an empty array, X_p, J_p,
    the first row of least J_p)."""
    n, dim = Xp.shape
    Xp, Jp = Xp.copy(), Jp.copy()
    Xn = X.copy() if move else np.empty((0, dim))
    first = 0
    for i in range(n):
        if f[i] < Jp[i]:
            Jp[i] = f[i]
            for d in range(dim):
                Xp[i, d] = Y[i, d]
                if move:
                    Xn[i, d] = Y[i, d]
        if Jp[i] < Jp[first]:
            first = i
    return Xn, Xp, Jp, first


@njit(cache=True)
def cauchy_kernel(g, scale, c, lower, upper):
    """g' = clip(g + (scale (X_U - X_L)) o c), one row (1, D)."""
    dim = g.shape[0]
    out = np.empty((1, dim))
    for d in range(dim):
        out[0, d] = np_clip(g[d] + (scale * (upper[d] - lower[d])) * c[d], lower[d], upper[d])
    return out
