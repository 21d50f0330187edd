"""The PSO family's array work compiled (numba): the same numbers as the numpy path.

``pso.move`` (PSO, SPSO, FWL-PSO), ``fermat_weber.geometric_median`` (FWL-PSO's attractor),
``llso.learn`` and ``tpcso.learn`` call these through ``base.swarm_kernels()`` when
``uavbench.numerics.kernels_enabled()`` (the learners, which draw, also when
``draws_agree()``); otherwise (``UAVBENCH_KERNELS=off``) their numpy lines run. The fused
loops of ``uavbench.fused.terrain_swarm`` call the same functions, and the whole of
LL-PSO's and TPCSO's generations (``shuffle``, ``level_weights``, ``roulette_index``,
``phase_targets``, ``compete_pairs``). Problem-agnostic: an algorithm never sees a problem.

The draws are numpy's calls in numpy's order, each as numpy draws it: r1, r2, r3 as one
``random((3, m, D))`` (the numbers of three calls in turn), LL-PSO's exemplars as
``integers`` of a size (where numpy's bound is an array, one call per level: numpy draws
its elements in turn, an empty range drawing nothing), a permutation as numpy's shuffle
draws it (32-bit ``integers`` masked and redrawn), the roulette's ``random()``.

Bit for bit with the numpy path, because every float operation is numpy's, in its order:

- the moves are elementwise: eq. (15) is ((w v + (c1 r1)(x_p - x)) + (c2 r2)(a - x)) as
  Python evaluates numpy's expression left to right, LL-PSO's and TPCSO's learner updates
  likewise; the box clips are ``np.minimum(np.maximum(x, lo), hi)`` with numpy's rules (NaN
  propagates, a tie returns the bound: the second operand);
- Weiszfeld's step (eqs. 4, 14) repeats numpy's reductions: ``np.einsum("ij,ij->i")`` as
  numpy's x86-64 baseline kernel adds (two lanes, products rounded then added, blocks of
  eight taken last to first, the odd tail padded with zeros, the lanes added last), the
  weights' sum as ``np.sum`` (0 + numpy's pairwise sum with eight accumulators), the rows
  in order as ``weighted_rows``. These reductions are numpy's build's, not IEEE's, so
  ``weiszfeld_agrees`` compares the compiled step with numpy's once per process; on a
  mismatch (another numpy build or CPU family) one warning line, and numpy's path;
- TPCSO's means are numpy's axis-0 sums (0 + the rows in order, for two or more columns;
  ``means_agree``), LL-PSO's level weights the C library's exp of each item (numba's
  ``math.exp`` calls it) over numpy's sum; ``draws_and_rules_agree`` checks these rules and
  the permutations against numpy and ``llso`` once per process.

No ``fastmath``: numba neither fuses a product into an add nor reorders a sum.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np
from numba import njit

from uavbench.numerics import pairwise
from uavbench.numerics.linked import linked_cache
from uavbench.numerics.pairwise import pairwise_sum

CACHE = linked_cache(__file__, pairwise.__file__)  # its functions link pairwise_sum
_AGREES: list[bool] = []    # the Weiszfeld self-check's verdict, once per process
_MEANS: list[bool] = []     # the row means' self-check verdict, once per process
_RULES: list[bool] = []     # the permutations' and roulette's self-check verdict
SELF_CHECK_SEED = 36        # the self-check's inputs


# ---- numpy's elementwise rules ----------------------------------------------------------


@njit(cache=CACHE)
def clip(x: float, lo: float, hi: float) -> float:
    """np.minimum(np.maximum(x, lo), hi) for one float: NaN propagates, a tie keeps the bound."""
    y = x if (x != x) or (lo < x) else lo
    return y if (y != y) or (y < hi) else hi


# ---- PSO's move, eqs. (15)-(18) ---------------------------------------------------------


@njit(cache=CACHE)
def pso_move(X: np.ndarray, V: np.ndarray, Xp: np.ndarray, R1: np.ndarray, R2: np.ndarray,
             attractor: np.ndarray, w: float, c1: float, c2: float, vmax: np.ndarray,
             lower: np.ndarray, upper: np.ndarray, mirror: bool) -> tuple[np.ndarray, np.ndarray]:
    """``pso.move``'s numpy lines for the (m, D) rows given: the new (V, X)."""
    m, dim = X.shape
    V_new, X_new = np.empty((m, dim)), np.empty((m, dim))
    for i in range(m):
        for d in range(dim):
            x = X[i, d]
            # velocity update, eq. (15); clamp, eq. (16)
            v = w * V[i, d] + (c1 * R1[i, d]) * (Xp[i, d] - x) \
                + (c2 * R2[i, d]) * (attractor[d] - x)
            v = clip(v, -vmax[d], vmax[d])
            # position update, eq. (17); bounds, eq. (18) ("mirror" first negates v)
            x = x + v
            if mirror and ((x < lower[d]) or (x > upper[d])):
                v = -v
            V_new[i, d] = v
            X_new[i, d] = clip(x, lower[d], upper[d])
    return V_new, X_new


# ---- the learners of LL-PSO and TPCSO ----------------------------------------------------


@njit(cache=CACHE)
def learner_row(X: np.ndarray, V: np.ndarray, i: int, a: int, y: np.ndarray, R: np.ndarray,
                r: int, w: float, phi: float, lower: np.ndarray, upper: np.ndarray,
                out: np.ndarray) -> bool:
    """Learner i (R's row r): v <- ((w r1) v + r2 (x_a - x)) + (phi r3)(y - x) into V[i],
    clip(x + v) into ``out``; y is LL-PSO's second exemplar or TPCSO's attractor a_k.
    False when a new coordinate is not finite."""
    finite = True
    for d in range(X.shape[1]):
        x = X[i, d]
        v = (w * R[0, r, d]) * V[i, d] + R[1, r, d] * (X[a, d] - x) \
            + (phi * R[2, r, d]) * (y[d] - x)
        V[i, d] = v
        out[d] = clip(x + v, lower[d], upper[d])
        finite = finite and np.isfinite(out[d])
    return finite


@njit(cache=CACHE)
def level_of(r: int, size: int, nl: int) -> int:
    """The level (1-based) of the learner at rank LS + r: min(rank // LS, NL - 1) + 1."""
    return min((size + r) // size, nl - 1) + 1


@njit(cache=CACHE)
def _per_level(m: int, size: int, nl: int, shift: int, rng: np.random.Generator) -> np.ndarray:
    """numpy's ``integers(0, max(level - shift, 1))`` over the m learners' levels: one
    ``integers`` of a size per level (ranks r..e-1 share it), in rank order."""
    out = np.empty(m, np.int64)
    r = 0
    while r < m:
        level, e = level_of(r, size, nl), r + 1
        while e < m and level_of(e, size, nl) == level:
            e += 1
        out[r:e] = rng.integers(0, max(level - shift, 1), e - r)
        r = e
    return out


@njit(cache=CACHE)
def exemplar_draws(m: int, size: int, nl: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``llso.exemplar_ranks`` for the m = n - LS learners of ranks LS..: the same draws and
    ranks (k1, k2). q1, q2, m1, m2 are ``integers`` of a size; l1 and l2, numpy's draws
    with one bound a learner (element by element, an empty range drawing nothing), are one
    ``integers`` of a size per level, whose learners share the bound."""
    q1 = rng.integers(0, size, m)
    q2 = rng.integers(0, size - 1, m)
    l1 = _per_level(m, size, nl, 1, rng)
    l2 = _per_level(m, size, nl, 2, rng)
    m1 = rng.integers(0, size, m)
    m2 = rng.integers(0, size, m)
    k1, k2 = np.empty(m, np.int64), np.empty(m, np.int64)
    for r in range(m):
        if level_of(r, size, nl) == 2:  # two distinct particles of level 1, the better first
            q = q2[r] + (1 if q2[r] >= q1[r] else 0)
            k1[r], k2[r] = min(q1[r], q), max(q1[r], q)
        else:  # one particle of each of two distinct better levels a < b
            b = l2[r] + (1 if l2[r] >= l1[r] else 0)
            k1[r] = min(l1[r], b) * size + m1[r]
            k2[r] = max(l1[r], b) * size + m2[r]
    return k1, k2


@njit(cache=CACHE)
def level_learn_into(X: np.ndarray, V: np.ndarray, order: np.ndarray, size: int, nl: int,
                     w: float, phi: float, lower: np.ndarray, upper: np.ndarray,
                     rng: np.random.Generator, X_out: np.ndarray) -> bool:
    """``llso.learn`` after the order: its draws (the exemplars, then r1, r2, r3 in one
    ``random`` call) and the learners order[LS:] moved, in place: their rows of V, their
    new positions into X_out (m, D), exemplars read from X as it is. False when a new
    coordinate is not finite."""
    m = X.shape[0] - size
    k1, k2 = exemplar_draws(m, size, nl, rng)
    R = rng.random((3, m, X.shape[1]))
    finite = True
    for r in range(m):
        finite = learner_row(X, V, order[size + r], order[k1[r]], X[order[k2[r]]], R, r, w,
                             phi, lower, upper, X_out[r]) and finite
    return finite


@njit(cache=CACHE)
def compete_pairs(perm0: np.ndarray, perm1: np.ndarray,
                  fitness: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    """``tpcso.pairs`` from the halves' permutations (numpy's draws): in each, the first
    half of the shuffled members meets the second (one left out if odd), the first the
    loser only if its cost is strictly larger; (winners, losers, half 1's count)."""
    split = perm0.shape[0] // 2
    m = split + perm1.shape[0] // 2
    win, lose = np.empty(m, np.int64), np.empty(m, np.int64)
    r = 0
    for perm in (perm0, perm1):
        half = perm.shape[0] // 2
        for j in range(half):
            first, second = perm[j], perm[half + j]
            if fitness[first] > fitness[second]:
                win[r], lose[r] = second, first
            else:
                win[r], lose[r] = first, second
            r += 1
    return win, lose, split


@njit(cache=CACHE)
def rows_mean(X: np.ndarray, rows: np.ndarray, out: np.ndarray) -> None:
    """X[rows].mean(axis=0) into ``out`` for two or more columns, as numpy computes it:
    each column 0 + the rows added in order (numpy's axis-0 sum of a C array; a single
    column would be a pairwise sum), over the count."""
    out[:] = 0.0
    for r in range(rows.shape[0]):  # row by row: each column's sum in the rows' order
        for d in range(X.shape[1]):
            out[d] = out[d] + X[rows[r], d]
    for d in range(X.shape[1]):
        out[d] = out[d] / rows.shape[0]


TOP_Q, OTHER_BEST = 0, 1  # phase_targets' phase-2 exemplars (tpcso.Params.phase2_exemplar)


@njit(cache=CACHE)
def phase_targets(X: np.ndarray, fitness: np.ndarray, half0: np.ndarray, half1: np.ndarray,
                  best_x: np.ndarray, current: int, exemplar: int, q: int) -> np.ndarray:
    """``tpcso.phase_attractors`` (2, D): phase 1 each half's mean, phase 3 X_G twice,
    phase 2 the other half's best (``OTHER_BEST``) or the mean of each half's q best by a
    stable sort (``TOP_Q``; q = 1: the mean of the two bests)."""
    out = np.empty((2, X.shape[1]))
    if current == 1:
        rows_mean(X, half0, out[0])
        rows_mean(X, half1, out[1])
    elif current == 3:
        out[0, :] = best_x
        out[1, :] = best_x
    else:
        ranked0 = half0[np.argsort(fitness[half0], kind="mergesort")]
        ranked1 = half1[np.argsort(fitness[half1], kind="mergesort")]
        if exemplar == OTHER_BEST:
            out[0, :] = X[ranked1[0]]
            out[1, :] = X[ranked0[0]]
        else:
            rows_mean(X, np.concatenate((ranked0[:q], ranked1[:q])), out[0])
            out[1, :] = out[0]
    return out


def means_agree() -> bool:
    """Whether ``rows_mean`` gives numpy's ``X[rows].mean(axis=0)`` here, on a fixed set of
    arrays: checked once per process; on a mismatch one warning line, and False (the
    caller keeps numpy's means)."""
    if not _MEANS:
        rng = np.random.default_rng(SELF_CHECK_SEED)
        same = True
        for n, dim in ((1, 2), (2, 3), (3, 2), (10, 30), (250, 30), (251, 60), (40, 7)):
            X = rng.standard_normal((n + 5, dim)) * 10.0 ** rng.uniform(-6.0, 6.0, (n + 5, dim))
            rows = np.sort(rng.permutation(n + 5)[:n])
            out = np.empty(dim)
            rows_mean(X, rows, out)
            same = same and np.array_equal(out, X[rows].mean(axis=0))
        if not same:
            warnings.warn("uavbench: the compiled row means are not numpy's on this install; "
                          "TPCSO's fused loop is off", RuntimeWarning, stacklevel=2)
        _MEANS.append(same)
    return _MEANS[0]


@njit(cache=CACHE)
def pair_learn_into(X: np.ndarray, V: np.ndarray, win: np.ndarray, lose: np.ndarray,
                    split: int, targets: np.ndarray, w: float, phi: float, lower: np.ndarray,
                    upper: np.ndarray, rng: np.random.Generator, X_out: np.ndarray) -> bool:
    """``tpcso.learn`` after the pairs: r1, r2, r3 in one ``random`` call, then each loser
    learns from its winner and a_k (``targets[0]`` for the first ``split`` losers, half 1's,
    ``targets[1]`` after), in place: their rows of V, their new positions into X_out (m, D).
    False when a new coordinate is not finite."""
    m = lose.shape[0]
    R = rng.random((3, m, X.shape[1]))
    finite = True
    for r in range(m):
        finite = learner_row(X, V, lose[r], win[r], targets[0 if r < split else 1], R, r, w,
                             phi, lower, upper, X_out[r]) and finite
    return finite


# ---- the draws and rules the fused loops take whole: numpy's shuffle, LL-PSO's roulette ----


@njit(cache=CACHE)
def shuffle(a: np.ndarray, rng: np.random.Generator) -> None:
    """``rng.shuffle(a)`` of a 1-D array below 2**32 items, in place, as numpy shuffles:
    from the last item down to the second, item i swapped with a uniform j in 0..i, drawn
    as numpy's ``random_interval`` draws it: the bit generator's next 32 bits
    (``integers(0, 2**32)``) masked to the smallest all-ones mask >= i, redrawn while
    above i. The 32-bit draws come in batches no longer than the swaps left (each swap
    takes at least one), so no draw is taken that numpy would not take."""
    bits = np.empty(0, np.int64)
    used = 0
    for i in range(a.shape[0] - 1, 0, -1):
        mask = i
        for shift in (1, 2, 4, 8, 16, 32):
            mask |= mask >> shift
        while True:
            if used == bits.shape[0]:
                bits = rng.integers(0, 4294967296, min(i, 64))
                used = 0
            j = bits[used] & mask
            used += 1
            if j <= i:
                break
        a[i], a[j] = a[j], a[i]


@njit(cache=CACHE)
def level_weights(records: np.ndarray, pressure: float) -> np.ndarray:
    """``llso.level_probabilities``: exp(pressure (r_k - max r)) by the C library's exp
    (numba's ``math.exp`` calls it), over numpy's sum of them."""
    top = records.max()
    z = np.empty(records.shape[0])
    for k in range(records.shape[0]):
        z[k] = math.exp(pressure * (records[k] - top))
    total = pairwise_sum(z)
    for k in range(records.shape[0]):
        z[k] = z[k] / total
    return z


@njit(cache=CACHE)
def roulette_index(p: np.ndarray, rng: np.random.Generator) -> int:
    """``llso.roulette``: the first cumulative probability (np.cumsum's running sum) >=
    (1 - r) times the last, r = ``rng.random()``; at most the last index."""
    c = np.empty(p.shape[0])
    c[0] = p[0]
    for k in range(1, p.shape[0]):
        c[k] = c[k - 1] + p[k]
    target = (1.0 - rng.random()) * c[-1]
    k = 0
    while k < c.shape[0] and c[k] < target:  # np.searchsorted(c, target), side "left"
        k += 1
    return min(k, p.shape[0] - 1)


@njit(cache=CACHE)
def relative_improvement(previous: float, current: float) -> float:
    """``llso.relative_improvement``: |F_prev - f*| / |F_prev| and its inf and 1e-100 rules."""
    if not np.isfinite(previous):
        return 1.0 if np.isfinite(current) else 0.0
    if abs(previous) < 1e-100:
        return 1.0
    return abs(previous - current) / abs(previous)


def draws_and_rules_agree() -> bool:
    """Whether ``shuffle`` draws numpy's permutations and ``level_weights``,
    ``roulette_index`` and ``relative_improvement`` give ``llso``'s numbers here, on fixed
    inputs and states: checked once per process; on a mismatch one warning line, and False
    (the fused loops that need them decline: numpy's path)."""
    if not _RULES:
        from uavbench.algorithms import llso

        same = True
        for n in (1, 2, 3, 250, 251, 1000):  # permutations: values and the states after
            ours, numpys = (np.random.default_rng(SELF_CHECK_SEED + n) for _ in range(2))
            for _ in range(3):
                a = np.arange(n) * 3
                shuffle(a, ours)
                same = same and np.array_equal(a, numpys.permutation(np.arange(n) * 3))
            same = same and ours.bit_generator.state == numpys.bit_generator.state
        rng = np.random.default_rng(SELF_CHECK_SEED)
        ours, numpys = (np.random.default_rng(SELF_CHECK_SEED) for _ in range(2))
        for _ in range(64):  # LL-PSO's records: roulettes and improvements
            records = rng.random(int(rng.integers(1, 9))) ** 3
            pressure = float(rng.uniform(0.0, 100.0))
            p = level_weights(records, pressure)
            same = same and np.array_equal(p, llso.level_probabilities(records, pressure))
            same = same and roulette_index(p, ours) == llso.roulette(p, numpys)
            a, b = (float(v) for v in rng.standard_normal(2) * 10.0 ** rng.uniform(-120, 3))
            same = same and relative_improvement(a, b) == llso.relative_improvement(a, b)
        for a, b in ((np.inf, np.inf), (np.inf, 2.0), (2.0, np.inf), (0.0, 1.0)):
            same = same and relative_improvement(a, b) == llso.relative_improvement(a, b)
        if not same:
            warnings.warn("uavbench: the compiled permutations or LL-PSO's roulette are not "
                          "numpy's on this install; their fused loops are off",
                          RuntimeWarning, stacklevel=2)
        _RULES.append(same)
    return _RULES[0]


# ---- Weiszfeld's iteration, eqs. (4), (13)-(14) ------------------------------------------


@njit(cache=CACHE)
def _distance(P: np.ndarray, i: int, F: np.ndarray) -> float:
    """sqrt(np.einsum("ij,ij->i", P - F, P - F)[i]): lane l adds the squares of elements
    l, l + 2, ..., a block of eight as s0 + (s2 + (s4 + (s6 + lane))); a last odd element
    meets a zero in the other lane; then 0 + (lane 0 + lane 1)."""
    dim = P.shape[1]
    lane0 = lane1 = 0.0
    j = 0
    while dim - j >= 8:
        e0, e1, e2, e3 = P[i, j] - F[j], P[i, j + 1] - F[j + 1], P[i, j + 2] - F[j + 2], \
            P[i, j + 3] - F[j + 3]
        e4, e5, e6, e7 = P[i, j + 4] - F[j + 4], P[i, j + 5] - F[j + 5], \
            P[i, j + 6] - F[j + 6], P[i, j + 7] - F[j + 7]
        lane0 = e0 * e0 + (e2 * e2 + (e4 * e4 + (e6 * e6 + lane0)))
        lane1 = e1 * e1 + (e3 * e3 + (e5 * e5 + (e7 * e7 + lane1)))
        j += 8
    while j < dim:
        e0 = P[i, j] - F[j]
        lane0 = e0 * e0 + lane0
        if j + 1 < dim:
            e1 = P[i, j + 1] - F[j + 1]
            lane1 = e1 * e1 + lane1
        else:
            lane1 = 0.0 * 0.0 + lane1
        j += 2
    return math.sqrt(0.0 + (lane0 + lane1))


@njit(cache=CACHE)
def _weighted_mean(w: np.ndarray, P: np.ndarray) -> np.ndarray:
    """weighted_rows(w, P) / w.sum(): each column w_0 P_0 + w_1 P_1 + ... in order, over
    numpy's sum of the weights."""
    p, dim = P.shape
    total = pairwise_sum(w)
    out = np.empty(dim)
    for d in range(dim):
        s = w[0] * P[0, d]
        for i in range(1, p):
            s = s + w[i] * P[i, d]
        out[d] = s / total
    return out


@njit(cache=CACHE)
def weiszfeld(P: np.ndarray, eta: np.ndarray, start: np.ndarray, centroid: bool,
              iterations: int, tol: float) -> np.ndarray:
    """``geometric_median``'s numpy lines on checked (p, D) points and (p,) weights: F_1 the
    weighted centroid (``centroid``) or ``start``, then ``iterations`` Weiszfeld steps;
    a point within ``tol`` of F_j (eq. 14, second branch) is returned."""
    p = P.shape[0]
    F = _weighted_mean(eta, P) if centroid else start.copy()
    d, inv = np.empty(p), np.empty(p)
    for _ in range(iterations):
        for i in range(p):
            d[i] = _distance(P, i, F)
        # d.min() <= tol, numpy's min (a NaN distance makes it NaN: no point coincides)
        low = d[0]
        for i in range(1, p):
            if not (low <= d[i]):
                low = d[i] if low == low else low
        if low <= tol:  # eq. (14), second branch: the first point within tol
            for i in range(p):
                if d[i] <= tol:
                    return P[i].copy()
        # eq. (14), first branch: F_{j+1} = (sum eta_i X_i / d_i) / (sum eta_i / d_i)
        for i in range(p):
            inv[i] = eta[i] / d[i]
        F = _weighted_mean(inv, P)
    return F


@njit(cache=CACHE)
def fermat_weber_point(Xp: np.ndarray, Jp: np.ndarray, count: int, finite_pool: bool,
                       previous: np.ndarray, from_previous: bool, iterations: int,
                       tol: float) -> np.ndarray:
    """``fwlpso.fermat_weber_attractor``: the ``count`` best personal bests by a stable sort
    (eq. 11; with ``finite_pool`` the infinite ones dropped when the best is finite), then
    their Fermat-Weber location from the centroid or from ``previous`` (eqs. 13-14)."""
    order = np.argsort(Jp, kind="mergesort")[:count]
    if finite_pool and np.isfinite(Jp[order[0]]):
        order = order[np.isfinite(Jp[order])]
    P = np.empty((order.shape[0], Xp.shape[1]))
    for k in range(order.shape[0]):
        P[k, :] = Xp[order[k], :]
    return weiszfeld(P, np.ones(order.shape[0]), previous, not from_previous, iterations, tol)


def weiszfeld_agrees(numpy_median: Callable[..., np.ndarray]) -> bool:
    """Whether ``weiszfeld`` gives ``numpy_median``'s numbers (``fermat_weber.weiszfeld_numpy``,
    passed in: (points, weights, iterations, start, tol)) on a fixed set of point clouds:
    checked once per process; on a mismatch one warning line, and False (numpy's path)."""
    if not _AGREES:
        rng = np.random.default_rng(SELF_CHECK_SEED)
        same = True
        for p, dim in ((1, 3), (5, 1), (9, 7), (25, 30), (25, 60), (17, 41), (130, 9)):
            P = rng.standard_normal((p, dim)) * 10.0 ** rng.uniform(-3.0, 3.0, (p, dim))
            eta = rng.uniform(0.5, 2.0, p)
            for weights, start in ((np.ones(p), None), (eta, P.mean(axis=0) + 0.5)):
                ours = weiszfeld(P, weights, np.zeros(dim) if start is None else start,
                                 start is None, 6, 1e-300)
                same = same and np.array_equal(ours, numpy_median(P, weights, 6, start, 1e-300))
        if not same:
            warnings.warn("uavbench: the compiled Weiszfeld step does not give numpy's sums on "
                          "this install; geometric_median takes numpy's path",
                          RuntimeWarning, stacklevel=2)
        _AGREES.append(same)
    return _AGREES[0]
