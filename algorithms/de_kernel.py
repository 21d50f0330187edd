"""Compiled inner loops of DE/rand/1/bin (``algorithms/de.py``), one pass each, no temporaries.

Each is tested bit for bit against the readable numpy reference it replaces
(``de.trial_vectors_reference``, ``de.distinct_others_reference``, ``de.settle_reference``,
``de.binomial_mask_reference``): the same float operations in the same order, and the random
numbers drawn by the caller with numpy.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavbench.algorithms.numpy_float import np_clip


@njit(cache=True)
def trial_kernel(X, start, stop, donors, scale, cross, lower, upper):
    """Trials of targets start..stop-1: y = x_a + beta o (x_b - x_c), clipped; binomial mix."""
    dim = X.shape[1]
    U = np.empty((stop - start, dim))
    for i in range(start, stop):
        a, b, c = donors[i, 0], donors[i, 1], donors[i, 2]
        for d in range(dim):
            # mutation, clipped to the box (np.minimum(np.maximum(y, lower), upper))
            y = X[a, d] + scale[i, d] * (X[b, d] - X[c, d])
            # (numpy returns the second operand, the bound, on a tie: -0.0 vs 0.0)
            y = np_clip(y, lower[d], upper[d])
            # binomial crossover with the target
            U[i - start, d] = y if cross[i, d] else X[i, d]
    return U


@njit(cache=True)
def skip_taken(draws):
    """Shift draw j of row i past i and the row's earlier values, in ascending order.

    ``draws`` (n, k): draw j uniform in {0..n-2-j}; returns (n, k) distinct values != i.
    """
    n, k = draws.shape
    out = np.empty((n, k), dtype=np.int64)
    ordered = np.empty(k + 1, dtype=np.int64)  # the row's values so far, kept sorted
    for i in range(n):
        ordered[0] = i
        for j in range(k):
            r = draws[i, j]
            for m in range(j + 1):  # ascending: each skip may expose the next
                r += r >= ordered[m]
            out[i, j] = r
            # insert r into the sorted values: one bubble pass, branch-free (random draws
            # would mispredict an insertion's branches)
            ordered[j + 1] = r
            for m in range(j + 1, 0, -1):
                a, b = ordered[m - 1], ordered[m]
                ordered[m - 1], ordered[m] = min(a, b), max(a, b)
    return out


@njit(cache=True)
def settle_kernel(P, J, U, f_trials, start, donors, in_place, strict):
    """Greedy selection of the trials of targets start..: (P, J, kept, first).

    In place, only the exact prefix is kept (``de.exact_prefix``): up to the first target
    with a donor among the batch's earlier targets whose trial was accepted. ``first``
    is the first kept trial of least cost (``np.argmin``, 0 when all are inf).
    """
    k = f_trials.shape[0]
    accept = np.empty(k, dtype=np.bool_)
    for i in range(k):  # strict "<" (YPEA107) or "<=" (Storn's code)
        accept[i] = f_trials[i] < J[start + i] if strict else f_trials[i] <= J[start + i]
    kept = k
    if in_place:
        for i in range(k):
            t = start + i
            stale = False
            for j in range(donors.shape[1]):
                d = donors[t, j]
                stale |= d >= start and d < t and accept[d - start]
            if stale:
                kept = i
                break
    P, J = P.copy(), J.copy()
    first = 0
    for i in range(kept):
        if accept[i]:
            P[start + i, :] = U[i, :]
            J[start + i] = f_trials[i]
        if f_trials[i] < f_trials[first]:
            first = i
    return P, J, kept, first


@njit(cache=True)
def mask_kernel(U, rate, j_rand):
    """The binomial crossover mask: U[i, d] <= CR, and True at d = j_rand[i]."""
    n, dim = U.shape
    cross = np.empty((n, dim), dtype=np.bool_)
    for i in range(n):
        for d in range(dim):
            cross[i, d] = U[i, d] <= rate
        cross[i, j_rand[i]] = True
    return cross
