"""Compiled passes of the real-coded GA (``algorithms/ga.py``), one pass each, no temporaries.

Each is tested bit for bit against the readable numpy reference it replaces
(``ga.roulette_parents_reference``, ``ga.offspring_reference``, ``ga.truncate_reference``):
the same float operations in the same order (``alpha x1 + (1 - alpha) x2`` as
``(alpha x1) + ((1 - alpha) x2)``; ``np.minimum(np.maximum(y, lo), hi)`` as two selects
that return the bound on a tie, -0.0 vs 0.0 included; ``np.cumsum`` is a sequential sum),
and the random numbers drawn by the caller with numpy.

``ga_terrain_run`` is GA's ``sweeps`` (stored runs on terrain): whole generations, ``ga.ask``
then ``ga.tell``, in one compiled loop, with every draw made on the generator's words in
ask's order (tested against ask and tell in tests/test_sweeps.py).
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.normal import standard_normal_kernel
from uavbench.algorithms.numpy_float import exp_each, np_clip, stable_argsort, vector_sum
from uavbench.algorithms.uniform import _fill_words, integers_kernel, next_double
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import cost_swarm


@njit(cache=True)
def roulette_kernel(weights, r, total):
    """Parents of the roulette wheel: the first i with cumsum(P)_i >= (1 - r) cumsum(P)_-1,
    P = weights / total.

    ``np.minimum(np.searchsorted(c, v, side="left"), n - 1)`` with ``c = np.cumsum(P)`` and
    ``v = (1 - r) c[-1]``: the leftmost i with c[i] >= v, found in a table of n equal-width
    buckets of [0, c[-1]] (an exact bracket, then a short scan: one c entry per bucket on
    average, whatever the weights, since the v are uniform).
    """
    n = weights.shape[0]
    c = np.empty(n)
    c[0] = weights[0] / total
    for i in range(1, n):  # np.cumsum of weights / total: a sequential sum
        c[i] = c[i - 1] + weights[i] / total
    top = c[n - 1]
    out = np.empty(r.shape[0], dtype=np.int64)
    width = top / n
    if not (width > 0 and width < np.inf):  # no buckets: a plain binary search
        for k in range(r.shape[0]):
            i = _lower_bound(c, (1.0 - r[k]) * top, 0, n)
            out[k] = i if i < n - 1 else n - 1
        return out
    # first[b]: the leftmost i with c[i] >= b width (0 for b = 0), first[n] = n
    first = np.empty(n + 1, dtype=np.int64)
    first[0], first[n] = 0, n
    i = 0
    for b in range(1, n):
        while i < n and c[i] < b * width:
            i += 1
        first[b] = i
    for k in range(r.shape[0]):
        v = (1.0 - r[k]) * top
        # the bucket b with b width <= v < (b + 1) width (b = 0 below, n - 1 above)
        b = int(v / width) if v / width < n else n - 1
        b = b if b > 0 else 0
        while b > 0 and b * width > v:
            b -= 1
        while b + 1 < n and (b + 1) * width <= v:
            b += 1
        # the answer lies in first[b] .. first[b + 1]: c[first[b] - 1] < v <= c[first[b + 1]]
        i = _lower_bound(c, v, first[b], first[b + 1])
        out[k] = i if i < n - 1 else n - 1
    return out


@njit(cache=True)
def _lower_bound(c, v, lo, hi):
    """The leftmost i in lo..hi with c[i] >= v (hi: none), for c ascending; a short scan
    first, then bisection."""
    for _ in range(4):
        if lo >= hi or not c[lo] < v:
            return lo
        lo += 1
    while lo < hi:
        mid = (lo + hi) >> 1
        if c[mid] < v:
            lo = mid + 1
        else:
            hi = mid
    return lo


@njit(cache=True)
def offspring_kernel(X, parents, alpha, mutant_of, keys, normals, mutation_step, lower, upper):
    """Blend-crossover children, then Gaussian mutants, clipped to the box: (offspring, tie).

    Row k < h = len(alpha): alpha o x1 + (1 - alpha) o x2 (x1, x2 = X[parents[2k]],
    X[parents[2k + 1]]); row h + k: alpha o x2 + (1 - alpha) o x1. Mutant m: X[mutant_of[m]]
    plus sigma_j normals[m, g] at the coordinate j of its g-th smallest key (argsort order).
    ``tie`` is True when a row's chosen keys are not strictly ordered (a tie with the
    chosen ones): argsort's order is then the sort's own, and the caller redoes it in numpy.
    """
    h, dim = alpha.shape
    m, genes = normals.shape
    out = np.empty((2 * h + m, dim))
    for k in range(h):  # blend crossover (YPEA101 UniformCrossover with alpha in [-g, 1+g])
        p, q = parents[2 * k], parents[2 * k + 1]
        for d in range(dim):
            a = alpha[k, d]
            out[k, d] = np_clip(a * X[p, d] + (1.0 - a) * X[q, d], lower[d], upper[d])
            out[h + k, d] = np_clip(a * X[q, d] + (1.0 - a) * X[p, d], lower[d], upper[d])
    step = np.empty(dim)
    chosen = np.empty(genes, dtype=np.int64)  # the row's `genes` smallest keys, ascending
    candidates = np.empty(dim, dtype=np.int64)
    key, index = np.empty(genes + 1), np.empty(genes + 1, dtype=np.int64)  # _smallest's scratch
    below = 3.0 * genes / dim  # keys are U[0, 1): ~3 genes candidates below, rarely < genes
    tie = False
    for i in range(m):  # Gaussian mutation of `genes` distinct coordinates (YPEA101 Mutate)
        # the candidates: the keys below `below` if at least `genes` are, else all keys
        count = 0
        for d in range(dim):
            candidates[count] = d
            count += keys[i, d] < below
        if count < genes:
            for d in range(dim):
                candidates[d] = d
            count = dim
        tie |= _smallest(keys[i], candidates, count, chosen, key, index)
        step[:] = 0.0
        for g in range(genes):
            j = chosen[g]
            step[j] = (mutation_step * (upper[j] - lower[j])) * normals[i, g]
        row = mutant_of[i]
        for d in range(dim):
            out[2 * h + i, d] = np_clip(X[row, d] + step[d], lower[d], upper[d])
    return out, tie


@njit(cache=True)
def _smallest(keys, candidates, count, chosen, key, index):
    """chosen <- the first ``count`` candidates' len(chosen) smallest keys, ascending; True
    when a key ties with one of them (argsort's order is then its own). ``key``, ``index``:
    scratch of len(chosen) + 1.

    Each candidate enters behind the kept ones and bubbles forward by compare-and-swap,
    branch-free (random keys would mispredict an insertion's branches); the one left
    behind the kept ones is dropped.
    """
    genes = chosen.shape[0]
    tie = False
    for c in range(count if genes > 0 else 0):
        top = c if c < genes else genes
        key[top], index[top] = keys[candidates[c]], candidates[c]
        for g in range(top, 0, -1):
            a, b = key[g - 1], key[g]
            tie |= a == b
            swap = b < a
            i, j = index[g - 1], index[g]
            key[g - 1], key[g] = (b if swap else a), (a if swap else b)
            index[g - 1], index[g] = (j if swap else i), (i if swap else j)
    for g in range(genes):
        chosen[g] = index[g]
    return tie


@njit(cache=True)
def truncate_kernel(X, fitness, Y, f_new, order):
    """(mu + lambda) truncation: the first n of the stable order of (fitness | f_new).

    ``fitness`` must be ascending (the sorted population) and ``order`` any ascending order
    of ``f_new`` (numpy's unstable sort): its runs of equal finite costs are put back in
    index order, which makes it the stable order; the stable order of the merge is then
    the merge of the two, the parents first on ties (an infinite child is never kept).
    Returns (X, fitness) of the n kept, the largest finite cost of both (-inf: none) and
    whether ``fitness`` was ascending (if not, nothing else is computed).
    """
    n, dim = X.shape
    m = f_new.shape[0]
    for i in range(n - 1):
        if fitness[i + 1] < fitness[i]:
            return np.empty((0, dim)), np.empty(0), -np.inf, False
    stable = order.copy()
    start = 0
    while start < m and f_new[stable[start]] < np.inf:  # each run of ties: by index
        stop = start + 1
        while stop < m and f_new[stable[stop]] == f_new[stable[start]]:
            stop += 1
        if stop - start > 1:
            stable[start:stop] = np.sort(stable[start:stop])
        start = stop
    Xk, fk = np.empty((n, dim)), np.empty(n)
    i = j = 0
    for k in range(n):  # the merge, a parent first on ties (i < n: only n are taken)
        if j < start and f_new[stable[j]] < fitness[i]:
            fk[k] = f_new[stable[j]]
            for d in range(dim):
                Xk[k, d] = Y[stable[j], d]
            j += 1
        else:
            fk[k] = fitness[i]
            for d in range(dim):
                Xk[k, d] = X[i, d]
            i += 1
    return Xk, fk, _finite_max(f_new, _finite_max(fitness, -np.inf)), True


@njit(cache=True)
def _finite_max(f, worst):
    """max(worst, the largest finite f_i)."""
    for k in range(f.shape[0]):
        if f[k] > worst and f[k] < np.inf:
            worst = f[k]
    return worst


@njit(cache=True)
def ga_terrain_run(X, fitness, worst, lower, upper, settings, kernel, words, buffer,
                   iterations):
    """``iterations`` GA generations in one loop, each ``ga.ask`` then ``ga.tell`` with the
    roulette selection: the weights exp(-beta J_i / J_worst) (the C library's exp, ``exp_each``)
    and their pairwise sum (``ga.roulette_terms``), the wheel's r (``roulette_kernel``), the
    blend factors alpha, the mutants' parents, sort keys and normals, in that order on the
    generator's words; ``offspring_kernel``, the costs (``kernel.cost_swarm``), then
    ``truncate_kernel`` on the stable order of the children's costs and WorstCost's update.

    ``settings`` = (nc, nm, genes, low, span, beta, mutation_step): alpha = low + span u.
    A generation that ``ga.ask``/``ga.tell`` would take to numpy (no positive roulette
    weight, tied sort keys, a population out of order) ends the loop before it, with the
    generator put back as it found it: the caller asks and tells that one. Returns (X,
    fitness, worst, done, finite, costs (done, nc + nm), bests (done,)); ``finite`` False
    when an offspring held a non-finite value (the caller refuses the run).
    """
    nc, nm, genes, low, span, beta, mutation_step = settings
    n, dim = X.shape
    h = nc // 2
    costs, bests = np.empty((iterations, 2 * h + nm)), np.empty(iterations)
    exponent, r, mutant_of = np.empty(n), np.empty(2 * h), np.empty(nm, np.int64)
    alpha, keys, normals = np.empty((h, dim)), np.empty((nm, dim)), np.empty((nm, genes))
    kept_words, kept_buffer = words.copy(), buffer.copy()
    for t in range(iterations):
        # the roulette weights (ga.roulette_terms, its unmasked branch), no draw yet
        if not (beta > 0 and worst > 0 and worst < np.inf):
            return X, fitness, worst, t, True, costs[:t], bests[:t]
        for i in range(n):
            exponent[i] = (-beta * fitness[i]) / worst
        weights = exp_each(exponent)
        total = vector_sum(weights)
        if not total > 0:
            return X, fitness, worst, t, True, costs[:t], bests[:t]
        kept_words[:] = words
        kept_buffer[:] = buffer
        # ask's draws, in its order: the wheel, alpha, the mutants' parents, keys, normals
        for k in range(2 * h):
            r[k] = next_double(words)
        parents = roulette_kernel(weights, r, total)
        flat = alpha.reshape(-1)
        _fill_words(flat, words)
        for k in range(flat.shape[0]):
            flat[k] = low + span * flat[k]
        integers_kernel(mutant_of, n, words, buffer)
        _fill_words(keys.reshape(-1), words)
        standard_normal_kernel(normals.reshape(-1), words)
        Y, tie = offspring_kernel(X, parents, alpha, mutant_of, keys, normals, mutation_step,
                                  lower, upper)
        if tie:  # argsort's own order of tied keys: numpy's generation (ga.offspring)
            words[:] = kept_words
            buffer[:] = kept_buffer
            return X, fitness, worst, t, True, costs[:t], bests[:t]
        f = costs[t]
        if not cost_swarm(Y, f, *kernel):
            return X, fitness, worst, t, False, costs[:t], bests[:t]
        # tell: (mu + lambda) truncation, WorstCost
        Xk, fk, merged_worst, ascending = truncate_kernel(X, fitness, Y, f, stable_argsort(f))
        if not ascending:  # ga.truncate_reference's case
            words[:] = kept_words
            buffer[:] = kept_buffer
            return X, fitness, worst, t, True, costs[:t], bests[:t]
        X, fitness, worst = Xk, fk, max(worst, merged_worst)
        bests[t] = fk[0]
    return X, fitness, worst, iterations, True, costs, bests
