"""Weiszfeld's iteration (eqs. 13-14) of ``algorithms/fermat_weber.py`` as one compiled loop.

Bit-identical to ``fermat_weber.geometric_median_reference`` (the readable numpy version): the
same float operations in the same order, each numpy call replaced by a loop that repeats it.

- ``np.einsum("ij,ij->i", diff, diff)``: numpy's ``sum_of_products_contig_contig_outstride0_two``
  loop, built for the wheel's x86-64-v2 baseline (two SSE lanes, no FMA): lane ``l`` sums the
  squares of columns ``l, l+2, l+4, ...``, eight columns at a time as
  ``acc = s_k + (s_{k+2} + (s_{k+4} + (s_{k+6} + acc)))``, then the leftover columns one
  pair at a time, and the row is ``0 + (lane_0 + lane_1)``;
- ``a.sum()`` on a contiguous vector: ``numpy_float.vector_sum`` (numpy's pairwise summation: eight
  accumulators up to 128 items, halves of a multiple of eight above);
- ``fermat_weber.weighted_rows(w, P)``, sum_i w_i P_i: the rows added in order, each product
  rounded before its sum, so the same on any machine (numpy's ``w @ P`` goes to BLAS, whose
  kernels sum in an order of their own for each CPU: OpenBLAS's Haswell and SkylakeX dgemv
  differ in the last bits);
- ``d.min() <= tol``: numpy's minimum propagates NaN, so a NaN distance blocks the early exit.

Only a C-contiguous float64 ``P`` takes this path;
``fermat_weber.geometric_median`` falls back to the reference for the rest.
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.numpy_float import copy_row, vector_sum
from uavbench.jit import njit


@njit(cache=True)
def row_square_norms(P, F, d):
    """``d = np.einsum("ij,ij->i", P - F, P - F)`` (see the module docstring for the order)."""
    p, dim = P.shape
    for i in range(p):
        a0 = 0.0
        a1 = 0.0
        k = 0
        while dim - k >= 8:
            s0 = P[i, k] - F[k]
            s1 = P[i, k + 1] - F[k + 1]
            s2 = P[i, k + 2] - F[k + 2]
            s3 = P[i, k + 3] - F[k + 3]
            s4 = P[i, k + 4] - F[k + 4]
            s5 = P[i, k + 5] - F[k + 5]
            s6 = P[i, k + 6] - F[k + 6]
            s7 = P[i, k + 7] - F[k + 7]
            a0 = s0 * s0 + (s2 * s2 + (s4 * s4 + (s6 * s6 + a0)))
            a1 = s1 * s1 + (s3 * s3 + (s5 * s5 + (s7 * s7 + a1)))
            k += 8
        while k < dim:
            s0 = P[i, k] - F[k]
            a0 = s0 * s0 + a0
            if k + 1 < dim:
                s1 = P[i, k + 1] - F[k + 1]
                a1 = s1 * s1 + a1
            k += 2
        d[i] = 0.0 + (a0 + a1)


@njit(cache=True)
def columns_square_norms(PT, F, d, a0, a1):
    """``row_square_norms`` of P from its transpose PT (D, p): row i's two lanes are a0[i]
    and a1[i] (scratch, (p,) each), summed in the same order, so d holds the same numbers;
    the loops run over the rows, which the compiler turns into vector instructions (each
    lane a row's own sum: nothing reassociated). 25 x 30 points, called in a compiled
    loop on the AMD VM: 163 against 312 ns."""
    dim, p = PT.shape
    for i in range(p):
        a0[i] = 0.0
        a1[i] = 0.0
    k = 0
    while dim - k >= 8:
        f0, f1, f2, f3 = F[k], F[k + 1], F[k + 2], F[k + 3]
        f4, f5, f6, f7 = F[k + 4], F[k + 5], F[k + 6], F[k + 7]
        for i in range(p):
            s0, s2, s4, s6 = PT[k, i] - f0, PT[k + 2, i] - f2, PT[k + 4, i] - f4, \
                PT[k + 6, i] - f6
            a0[i] = s0 * s0 + (s2 * s2 + (s4 * s4 + (s6 * s6 + a0[i])))
        for i in range(p):
            s1, s3, s5, s7 = PT[k + 1, i] - f1, PT[k + 3, i] - f3, PT[k + 5, i] - f5, \
                PT[k + 7, i] - f7
            a1[i] = s1 * s1 + (s3 * s3 + (s5 * s5 + (s7 * s7 + a1[i])))
        k += 8
    while k < dim:  # the leftover columns, a pair at a time
        f0 = F[k]
        for i in range(p):
            s0 = PT[k, i] - f0
            a0[i] = s0 * s0 + a0[i]
        if k + 1 < dim:
            f1 = F[k + 1]
            for i in range(p):
                s1 = PT[k + 1, i] - f1
                a1[i] = s1 * s1 + a1[i]
        k += 2
    for i in range(p):
        d[i] = 0.0 + (a0[i] + a1[i])


@njit(cache=True)
def weighted_point_sum(w, P, out):
    """``out[:] = fermat_weber.weighted_rows(w, P)``: out = w_0 P_0, then out += w_i P_i for
    i = 1 .. p-1 (a product, then a sum: no fused multiply-add)."""
    p, dim = P.shape
    for k in range(dim):
        out[k] = w[0] * P[0, k]
    for i in range(1, p):
        for k in range(dim):
            out[k] = out[k] + w[i] * P[i, k]


@njit(cache=True)
def first_within(d, tol):
    """Eq. (14)'s test ``d.min() <= tol`` then ``argmax(d <= tol)``: the index, or -1."""
    dmin = d[0]
    for i in range(d.size):
        if np.isnan(d[i]):
            return -1
        if d[i] < dmin:
            dmin = d[i]
    if not dmin <= tol:
        return -1
    for i in range(d.size):
        if d[i] <= tol:
            return i
    return -1


@njit(cache=True)
def weiszfeld(P, eta, F, iterations, tol):
    """``iterations`` Weiszfeld steps from ``F`` (updated in place), eqs. (13)-(14).

    Returns -1 when all steps ran (the estimate is in ``F``), or the index of the point the
    estimate coincided with (eq. 14, second branch; the caller returns that point).
    """
    p, dim = P.shape
    d = np.empty(p)
    inv = np.empty(p)
    num = np.empty(dim)
    PT, a0, a1 = np.ascontiguousarray(P.T), np.empty(p), np.empty(p)  # the norms' layout
    for _ in range(iterations):
        columns_square_norms(PT, F, d, a0, a1)
        for i in range(p):
            d[i] = np.sqrt(d[i])
        hit = first_within(d, tol)
        if hit >= 0:  # eq. (14), second branch: F_j coincides with a point
            return hit
        # eq. (14), first branch: F_{j+1} = (sum eta_i X_i / d_i) / (sum eta_i / d_i)
        for i in range(p):
            inv[i] = eta[i] / d[i]
        weighted_point_sum(inv, P, num)
        total = vector_sum(inv)
        for k in range(dim):
            F[k] = num[k] / total
    return -1


@njit(cache=True)
def centroid(P, eta):
    """F_1 = weighted_rows(eta, P) / eta.sum(), the weighted centroid (docs/fidelity.md
    §F1)."""
    F = np.empty(P.shape[1])
    weighted_point_sum(eta, P, F)
    total = vector_sum(eta)
    for k in range(F.size):
        F[k] = F[k] / total
    return F


@njit(cache=True)
def stable_head(J, p):
    """``np.argsort(J, kind="stable")[:p]`` (eq. 11a, docs/fidelity.md §F10) without sorting J.

    A stable ascending order is unique, so keeping the p first rows by insertion gives the
    same indices: row i enters when it is strictly below the p-th kept row and goes after
    every kept row of equal cost. Returns an empty array when J holds a NaN (numpy sorts
    NaN last; the caller then sorts).
    """
    for i in range(J.size):
        if np.isnan(J[i]):
            return np.empty(0, np.int64)
    head = np.empty(min(p, J.size), np.int64)
    kept = 0
    for i in range(J.size):
        v = J[i]
        if kept == head.size:
            if not v < J[head[kept - 1]]:
                continue
            j = kept - 1  # the last kept row drops out
        else:
            j = kept
            kept += 1
        while j > 0 and J[head[j - 1]] > v:
            head[j] = head[j - 1]
            j -= 1
        head[j] = i
    return head


@njit(cache=True)
def elite_median(Jp, Xp, count, finite_only, iterations, tol, start, from_start):
    """FWL-PSO's attractor (``fwlpso.fermat_weber_attractor``) in one call: the ``count``
    best personal bests (eq. 11, ``stable_head``; ``finite_only``: the inf ones dropped
    when the best is finite), F_1 their centroid or ``start`` (``from_start``), then
    ``weiszfeld``; eq. (14)'s second branch returns the point it met. An empty array when
    Jp holds a NaN (the caller then takes numpy's sort)."""
    order = stable_head(Jp, count)
    if order.size == 0:
        return np.empty(0)
    if finite_only and np.isfinite(Jp[order[0]]):
        kept = 0
        for j in range(order.size):
            if np.isfinite(Jp[order[j]]):
                order[kept] = order[j]
                kept += 1
        order = order[:kept]
    P = np.empty((order.size, Xp.shape[1]))
    for j in range(order.size):
        copy_row(P, j, Xp, order[j])
    eta = np.ones(order.size)
    F = start.copy() if from_start else centroid(P, eta)
    hit = weiszfeld(P, eta, F, iterations, tol)
    return F if hit < 0 else P[hit].copy()
