"""SHADE's generation compiled (numba): the same numbers as ``algorithms.shade``'s numpy path.

L-SHADE and jSO call ``ask_generation`` and ``tell_selection`` (through ``shade.compiled``)
when ``uavbench.numerics.kernels_enabled()`` and the compiled draws and sums are numpy's
here (``agrees``); otherwise the numpy path runs. Problem-agnostic: an algorithm never
sees a problem.

Bit for bit with the numpy path (``shade.sample_parameters`` .. ``shade.tell_generation``):

- the draws are numpy's calls in numpy's order, each a whole array as numpy draws it
  (``integers`` of a size buffers its 32-bit halves per call): the slots r_i, the normals
  of CR_i (``rng.normal(M_CR,r, 0.1)`` is M_CR,r + 0.1 z_i, z_i standard normal), the
  Cauchy F_i and their redraws round by round, the pbest picks, the two donor draws, the
  crossover's U[0,1) (N, D) then j_rand, the archive's deletion keys;
- each float operation is numpy's, in its order: v_ij = (x_ij + F_w,i (x_pbest,j - x_ij))
  + F_i (x_r1,j - x_r2,j); ``np.clip`` as max-then-min; the stable sorts are mergesorts;
- the sums of the weights and of the weighted Lehmer means are numpy's pairwise sums
  (``numerics.pairwise.pairwise_sum``: numpy's ``np.sum`` of a contiguous float64 array);
  ``sums_agree`` checks it against ``np.sum`` once per process, and on a mismatch (a future
  numpy) the numpy path runs.

Sources of each step: the docstrings of ``algorithms.shade`` (SHADE, L-SHADE, jSO).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbench.numerics import draws_agree, pairwise
from uavbench.numerics.linked import linked_cache
from uavbench.numerics.pairwise import pairwise_sum, sums_agree

CACHE = linked_cache(__file__, pairwise.__file__)  # its functions link pairwise_sum


def agrees() -> bool:
    """The compiled draws (``uavbench.numerics.draws_agree``) and sums are numpy's here."""
    return draws_agree() and sums_agree()


# ---- ask: parameters, mutation, repair, crossover, deletion keys ---------------------------


@njit(cache=CACHE)
def _scale_factors(rng, mean: np.ndarray, spread: float) -> np.ndarray:
    """``shade.sample_f``: F_i = M_F,r + 0.1 Cauchy; the non-positive ones redrawn together,
    in index order, round after round; then min(F_i, 1)."""
    n = mean.shape[0]
    draw = rng.standard_cauchy(n)
    F = np.empty(n)
    bad = 0
    for i in range(n):
        F[i] = mean[i] + spread * draw[i]
        bad += F[i] <= 0.0
    while bad:
        draw = rng.standard_cauchy(bad)
        j, bad = 0, 0
        for i in range(n):
            if F[i] <= 0.0:
                F[i] = mean[i] + spread * draw[j]
                j += 1
                bad += F[i] <= 0.0
    for i in range(n):
        F[i] = F[i] if F[i] < 1.0 else 1.0
    return F


@njit(cache=CACHE)
def ask_generation(rng, X: np.ndarray, fitness: np.ndarray, archive: np.ndarray,
                   memory_f: np.ndarray, memory_cr: np.ndarray, terminal: np.ndarray,
                   lower: np.ndarray, upper: np.ndarray, p: float, cr_floor: float,
                   f_cap: float, fw_factor: float, f_spread: float,
                   cr_spread: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """One generation's (U, F, CR, deletion keys): ``shade.sample_parameters``, jSO's stage
    clamps (CR_i = max(CR_i, cr_floor), F_i = min(F_i, f_cap)) and F_w = fw_factor F_i,
    then ``shade.generation`` (L-SHADE: -inf, +inf and 1, which change nothing)."""
    n, dim = X.shape
    archived = archive.shape[0]
    # r_i, then CR_i = randn(M_CR,r, 0.1) clipped to [0, 1], 0 where terminal (SHADE)
    slots = rng.integers(0, memory_f.shape[0], n)
    z = rng.standard_normal(n)
    CR = np.empty(n)
    mean_f = np.empty(n)
    for i in range(n):
        c = memory_cr[slots[i]] + cr_spread * z[i]
        c = c if c > 0.0 else 0.0
        c = c if c < 1.0 else 1.0
        CR[i] = 0.0 if terminal[slots[i]] else c
        mean_f[i] = memory_f[slots[i]]
    # F_i = randc(M_F,r, 0.1) (SHADE); jSO's stage clamps; F_w (jSO current-to-pBest-w/1)
    F = _scale_factors(rng, mean_f, f_spread)
    Fw = np.empty(n)
    for i in range(n):
        CR[i] = CR[i] if CR[i] >= cr_floor else cr_floor
        F[i] = F[i] if F[i] <= f_cap else f_cap
        Fw[i] = fw_factor * F[i]
    # x_pbest uniform among the round(N p) best, at least 2 (stable order)
    top = min(max(2.0, math.floor(n * p + 0.5)), n)
    picks = rng.random(n)
    order = stable_head(fitness, int(top))
    # r1 from P \ {i}; r2 from P u A \ {i, r1}: uniform draws stepped past the taken
    draw1 = rng.integers(0, n - 1, n)
    draw2 = rng.integers(0, n + archived - 2, n)
    # binomial crossover's U[0,1) (N, D), then j_rand; the archive's deletion keys
    cross = rng.random((n, dim))
    j_rand = rng.integers(0, dim, n)
    keys = rng.random(archived + n)
    U = np.empty((n, dim))
    for i in range(n):
        r1 = draw1[i] + (draw1[i] >= i)
        low, high = min(i, r1), max(i, r1)
        r2 = draw2[i]
        r2 += r2 >= low
        r2 += r2 >= high
        x_i, x_best, x_r1 = X[i], X[order[int(picks[i] * top)]], X[r1]
        x_r2 = X[r2] if r2 < n else archive[r2 - n]
        scale, weighted, rate, forced = F[i], Fw[i], CR[i], j_rand[i]
        cross_i, u_i = cross[i], U[i]
        for d in range(dim):  # every v_ij formed, as numpy does, then selected
            x = x_i[d]
            # current-to-pbest/1: v = x + F_w (x_pbest - x) + F (x_r1 - x_r2)
            v = x + weighted * (x_best[d] - x) + scale * (x_r1[d] - x_r2[d])
            # midpoint repair of a violated bound (SHADE)
            v = (lower[d] + x) / 2.0 if v < lower[d] else v
            v = (upper[d] + x) / 2.0 if v > upper[d] else v
            # binomial crossover: v where U[0,1) <= CR_i or at j_rand
            u_i[d] = v if (cross_i[d] <= rate) | (d == forced) else x
    return U, F, CR, keys


# ---- tell: selection, archive, memory, population reduction --------------------------------


@njit(cache=CACHE)
def _kth_smallest(values: np.ndarray, k: int) -> float:
    """The k-th smallest of ``values`` (0-based; no NaN): quickselect on a copy, the middle
    entry as pivot, equal entries split between both sides (Hoare's partition)."""
    a = values.copy()
    lo, hi = 0, a.shape[0] - 1
    while lo < hi:
        pivot = a[(lo + hi) // 2]
        i, j = lo, hi
        while i <= j:
            while a[i] < pivot:
                i += 1
            while a[j] > pivot:
                j -= 1
            if i <= j:
                a[i], a[j] = a[j], a[i]
                i += 1
                j -= 1
        if k <= j:
            hi = j
        elif k >= i:
            lo = i
        else:  # between the two sides: equal to the pivot
            return a[k]
    return a[k]


@njit(cache=CACHE)
def stable_smallest(values: np.ndarray, count: int) -> np.ndarray:
    """Which entries the first ``count`` of the stable ascending order (``base.stable_order``)
    holds, as a mask, without the sort: the entries below the count-th smallest value t,
    then the first entries equal to t in index order (``values`` hold no NaN)."""
    n = values.shape[0]
    keep = np.zeros(n, dtype=np.bool_)
    if count >= n:
        keep[:] = True
        return keep
    if count <= 0:
        return keep
    t = _kth_smallest(values, count - 1)
    ties = count
    for i in range(n):
        if values[i] < t:
            ties -= 1
    for i in range(n):
        if values[i] < t:
            keep[i] = True
        elif values[i] == t and ties > 0:
            keep[i] = True
            ties -= 1
    return keep


@njit(cache=CACHE)
def stable_head(values: np.ndarray, count: int) -> np.ndarray:
    """``base.stable_order(values)[:count]``: the ``count`` smallest (``stable_smallest``),
    in index order, then merge-sorted by value, bottom-up, the left one first on a tie."""
    keep = stable_smallest(values, count)
    src = np.empty(min(max(count, 0), values.shape[0]), dtype=np.int64)
    m = 0
    for i in range(values.shape[0]):
        if keep[i]:
            src[m] = i
            m += 1
    dst = np.empty_like(src)
    width = 1
    while width < m:
        for lo in range(0, m, 2 * width):
            mid, hi = min(lo + width, m), min(lo + 2 * width, m)
            i, j = lo, mid
            for k in range(lo, hi):
                if j < hi and (i >= mid or values[src[j]] < values[src[i]]):
                    dst[k] = src[j]
                    j += 1
                else:
                    dst[k] = src[i]
                    i += 1
        src, dst = dst, src
        width *= 2
    return src


@njit(cache=CACHE)
def _lehmer(values: np.ndarray, weights: np.ndarray) -> tuple[float, float]:
    """(sum w S^2, sum w S), each numpy's sum of the products (L-SHADE's Lehmer mean)."""
    square = np.empty(values.shape[0])
    plain = np.empty(values.shape[0])
    for i in range(values.shape[0]):
        square[i] = weights[i] * (values[i] * values[i])
        plain[i] = weights[i] * values[i]
    return pairwise_sum(square), pairwise_sum(plain)


@njit(cache=CACHE)
def tell_selection(U: np.ndarray, fitness: np.ndarray, X: np.ndarray, old: np.ndarray,
                   archive: np.ndarray, F: np.ndarray, CR: np.ndarray, keys: np.ndarray,
                   memory_f: np.ndarray, memory_cr: np.ndarray, terminal: np.ndarray,
                   slot: int, averaged: bool, fixed_last: bool, n_next: int,
                   archive_rate: float):
    """``shade.tell_generation`` after the first population: (X, J, archive, M_F, M_CR,
    terminal, k, the first row of least cost among the trials)."""
    n, dim = X.shape
    # selection: u_i replaces x_i if f(u_i) <= f(x_i); a strict improvement is a success
    Xn, J = np.empty((n, dim)), np.empty(n)
    success, won = np.empty(n, dtype=np.int64), 0
    for i in range(n):
        replaced = fitness[i] <= old[i]
        source = U[i] if replaced else X[i]
        for d in range(dim):
            Xn[i, d] = source[d]
        J[i] = fitness[i] if replaced else old[i]
        if fitness[i] < old[i]:
            success[won] = i
            won += 1
    # the memory entry k from S_F, S_CR and the improvement weights (SHADE, L-SHADE, jSO)
    M_F, M_CR, term = memory_f.copy(), memory_cr.copy(), terminal.copy()
    if won:
        weights, S_F, S_CR = np.empty(won), np.empty(won), np.empty(won)
        infinite, top_cr = 0, CR[success[0]]
        for j in range(won):
            i = success[j]
            S_F[j], S_CR[j] = F[i], CR[i]
            top_cr = max(top_cr, CR[i])
            if math.isinf(old[i]) and math.isfinite(fitness[i]):
                infinite += 1
        if infinite:  # the infinite improvements share the weight (shade.improvement_weights)
            for j in range(won):
                i = success[j]
                weights[j] = (1.0 if math.isinf(old[i]) and math.isfinite(fitness[i])
                              else 0.0) / infinite
        else:
            delta = np.empty(won)
            for j in range(won):
                delta[j] = abs(old[success[j]] - fitness[success[j]])
            total = pairwise_sum(delta)
            for j in range(won):
                weights[j] = delta[j] / total
        k = slot
        square, plain = _lehmer(S_F, weights)
        new_f = square / plain
        M_F[k] = (new_f + M_F[k]) / 2.0 if averaged else new_f
        square, plain = _lehmer(S_CR, weights)
        if term[k] or top_cr == 0.0 or plain == 0.0:
            term[k] = True
        else:
            new_cr = square / plain
            M_CR[k] = (new_cr + M_CR[k]) / 2.0 if averaged else new_cr
        cycle = M_F.shape[0] - 1 if fixed_last else M_F.shape[0]
        slot = (k + 1) % cycle
    # the trials' best: the first row of least cost (row 0 when all are infinite)
    first = 0
    for i in range(n):
        if fitness[i] < fitness[first]:
            first = i
    # LPSR: the N_{G+1} best (ties: the later ones deleted), in their order
    if n_next < n:
        keep = stable_smallest(J, n_next)
        Xk, Jk, row = np.empty((n_next, dim)), np.empty(n_next), 0
        for i in range(n):
            if keep[i]:
                for d in range(dim):
                    Xk[row, d] = Xn[i, d]
                Jk[row] = J[i]
                row += 1
        Xn, J = Xk, Jk
    # the parents beaten strictly join the archive; |A| = round(r_arc N): random deletion,
    # the rows of the smallest keys kept in their order
    held = archive.shape[0]
    capacity = int(math.floor(archive_rate * Xn.shape[0] + 0.5))
    kept = stable_smallest(keys[:held + won], capacity)
    pool = np.empty((min(held + won, capacity), dim))
    row = 0
    for j in range(held + won):
        if kept[j]:
            source = archive[j] if j < held else X[success[j - held]]
            for d in range(dim):
                pool[row, d] = source[d]
            row += 1
    return Xn, J, pool, M_F, M_CR, term, slot, first
