"""The TPCSO loser update of ``algorithms/tpcso.py`` as one compiled pass over the pairs.

``pair_move`` does what ``tpcso.learn_reference`` does with ``compete`` per half and a dozen
swarm-wide numpy calls: pair the permuted members of each half (the first of a pair loses
only on a strictly larger cost, CSO_original.m), and move each loser towards its winner and
its half's attractor a_k (docs/fidelity.md §T2, §T3) with the row rule LL-PSO shares
(``llso_kernel.learn_row``). Bit-identical to the numpy code (tests/test_tpcso_kernel.py);
the permutations and the random matrices are drawn by the caller, in numpy.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavbench.algorithms.llso_kernel import learn_row


@njit(cache=True)
def _half(X, V, fitness, perm, k, A, R, start, w, phi, lower, upper, losers, Vn, Xn):
    """The pairs of half k (``tpcso.compete``), written from row ``start``; rows written."""
    m = perm.shape[0] // 2
    for p in range(m):
        first, second = perm[p], perm[m + p]
        first_loses = fitness[first] > fitness[second]
        winner, loser = (second, first) if first_loses else (first, second)
        j = start + p
        losers[j] = loser
        learn_row(X, V, loser, X, winner, A, k, R, j, w, phi, lower, upper, Vn, Xn)
    return m


@njit(cache=True)
def pair_move(X, V, fitness, perm0, perm1, A, R, w, phi, lower, upper):
    """Both halves' losers, half 1's pairs first: (losers, Vn, Xn).

    ``perm0``/``perm1`` are the halves' permuted members, ``A`` the (2, D) attractors and R
    the (3, M, D) matrices r1, r2, r3 (M the number of pairs).
    """
    m = perm0.shape[0] // 2 + perm1.shape[0] // 2
    dim = X.shape[1]
    losers = np.empty(m, dtype=np.int64)
    Vn, Xn = np.empty((m, dim)), np.empty((m, dim))
    start = _half(X, V, fitness, perm0, 0, A, R, 0, w, phi, lower, upper, losers, Vn, Xn)
    _half(X, V, fitness, perm1, 1, A, R, start, w, phi, lower, upper, losers, Vn, Xn)
    return losers, Vn, Xn
