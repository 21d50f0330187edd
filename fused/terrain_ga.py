"""GA's generations on the terrain problem, compiled with its cost (``fused.FUSED``).

The numbers of ``algorithms/ga.py``'s ask/tell (YPEA101), generation by generation: the
roulette weights P_i ~ exp(-beta J_i / J_worst) are computed by ``ga.roulette_weights``
itself (the C library's ``exp``, as the generic loop) and summed by ``np.cumsum``; the rest
of the generation is one compiled call: the parents (the first i with cumsum(P)_i >=
(1 - r) sum(P), or uniform for ``selection: random``), the blend crossover, the Gaussian
mutation of ceil(mu D) genes, the clip to the box, one block priced, and the (mu + lambda)
truncation as a merge of the sorted parents with the stably sorted offspring (the stable
order of the merged population: a tie keeps the parent first). The randoms are numba's
``Generator`` draws in ``ga.ask``'s order (``random``, ``random``, ``integers``,
``random``, ``standard_normal``: numpy's stream, guarded by the self-check of
``uavbench.numerics``); the float operations are numpy's, element by element.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from uavbench.algorithms.base import evolve
from uavbench.fused import Iterations, iterations_left
from uavbench.fused.terrain import clip_one, linked_cache
from uavbench.problems.terrain.kernel import block_scratch, price_blocks, rows_finite

CACHE = linked_cache(__file__)


@njit(cache=CACHE)
def _parents(rng, cumulative, roulette, count, n):
    """``ga.select``'s parents: roulette (``ga.roulette_parents`` on U[0, 1) draws) or
    uniform (``integers``)."""
    if not roulette:
        return rng.integers(0, n, size=count)
    r = rng.random(count)
    total = cumulative[-1]
    parents = np.empty(count, dtype=np.int64)
    for k in range(count):
        # np.searchsorted(cumulative, (1 - r) sum(P), side="left"), at most N - 1
        v = (1.0 - r[k]) * total
        lo, hi = 0, n
        while lo < hi:
            mid = (lo + hi) // 2
            if cumulative[mid] < v:
                lo = mid + 1
            else:
                hi = mid
        parents[k] = min(lo, n - 1)
    return parents


@njit(cache=CACHE)
def _offspring(X, parents, rng, low, spread, nm, genes, sigma, lower, upper, Y):
    """``ga.ask``'s offspring into Y (nc + nm, D): the children of the couples (parents[0::2],
    parents[1::2]), stacked as ``ga.blend_crossover`` stacks them, then the mutants of
    ``ga.mutate``, all clipped to the box (``ga.offspring``)."""
    n, dim = X.shape
    half = parents.shape[0] // 2
    # blend crossover: alpha ~ U(-gamma, 1 + gamma)^D per couple
    A = rng.random((half, dim))
    mutant_of = rng.integers(0, n, size=nm)
    keys, normals = rng.random((nm, dim)), rng.standard_normal((nm, genes))
    for k in range(half):
        p, q = parents[2 * k], parents[2 * k + 1]
        for d in range(dim):
            a = low + spread * A[k, d]
            # alpha o x1 + (1 - alpha) o x2, then alpha o x2 + (1 - alpha) o x1
            Y[k, d] = clip_one(a * X[p, d] + (1.0 - a) * X[q, d], lower[d], upper[d])
            Y[half + k, d] = clip_one(a * X[q, d] + (1.0 - a) * X[p, d], lower[d], upper[d])
    step = np.empty(dim)
    chosen = np.empty(dim, dtype=np.bool_)
    for m in range(nm):
        # sigma_j N(0, 1) at the genes of the ``genes`` smallest keys, in ascending order
        step[:] = 0.0
        chosen[:] = False
        for g in range(genes):
            best = -1
            for d in range(dim):
                if not chosen[d] and (best < 0 or keys[m, d] < keys[m, best]):
                    best = d
            chosen[best] = True
            step[best] = sigma[best] * normals[m, g]
        row, parent = 2 * half + m, mutant_of[m]
        for d in range(dim):
            Y[row, d] = clip_one(X[parent, d] + step[d], lower[d], upper[d])


@njit(cache=CACHE)
def _stable_order(f):
    """``np.argsort(f, kind="stable")`` for costs without NaN: a bottom-up merge sort of the
    indices, a tie keeping the earlier index first (written out: numba's own mergesort
    compiles a few times longer)."""
    m = f.shape[0]
    order, spare = np.arange(m), np.empty(m, dtype=np.int64)
    width = 1
    while width < m:
        for lo in range(0, m, 2 * width):  # merge the runs lo..mid-1 and mid..hi-1
            mid, hi = min(lo + width, m), min(lo + 2 * width, m)
            i, j = lo, mid
            for k in range(lo, hi):
                if j >= hi or (i < mid and f[order[i]] <= f[order[j]]):
                    spare[k] = order[i]
                    i += 1
                else:
                    spare[k] = order[j]
                    j += 1
        order, spare = spare, order
        width *= 2
    return order


@njit(cache=CACHE)
def _truncate(X, fitness, Y, f_new, X_keep, f_keep):
    """``ga.truncate`` into X_keep, f_keep: the first N of the stable order of (X | Y) with
    X sorted ascending, a merge that takes the parent on a tie; returns the merge's worst
    finite cost (-inf: none)."""
    n, m = fitness.shape[0], f_new.shape[0]
    order = _stable_order(f_new)
    i = j = 0
    for k in range(n):
        if j >= m or (i < n and fitness[i] <= f_new[order[j]]):
            X_keep[k, :], f_keep[k] = X[i, :], fitness[i]
            i += 1
        else:
            X_keep[k, :], f_keep[k] = Y[order[j], :], f_new[order[j]]
            j += 1
    worst = -np.inf
    for values in (fitness, f_new):
        for v in values:
            if math.isfinite(v) and v > worst:
                worst = v
    return worst


@njit(cache=CACHE)
def _ga_generation(X, fitness, cumulative, roulette, nm, genes, low, spread, sigma, lower,
                   upper, rng, kernel, costs, Y, X_keep, f_keep):
    """One generation in place (X, fitness: sorted ascending): (finite, the merge's worst
    finite cost); ``costs`` gets the offspring's costs in order."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    parents = _parents(rng, cumulative, roulette, Y.shape[0] - nm, n)
    _offspring(X, parents, rng, low, spread, nm, genes, sigma, lower, upper, Y)
    if not rows_finite(Y, 0, Y.shape[0]):  # the problem refuses a non-finite candidate
        return False, -np.inf
    x, y, z, out, work = block_scratch(dim)
    price_blocks(Y, costs, x, y, z, out, work, spherical, start, end, ncols, nrows, zlo, zhi,
                 azimuth_from_y, variant, H, threats, zmin, zmax, cp)
    worst = _truncate(X, fitness, Y, costs, X_keep, f_keep)
    X[:, :] = X_keep
    fitness[:] = f_keep
    return True, worst


def ga_iterations(params, state, rng: np.random.Generator, problem, iterations: int | None,
                  evaluations: int | None) -> Iterations | None:
    """The fused loop of GA (``algorithms/ga.py``) on a terrain problem: whole generations
    of nc + nm rows. None for tournament selection, before the first ``tell``, for an
    unsorted population, or with the numpy cost backend."""
    from uavbench.algorithms.ga import offspring_counts, roulette_weights

    nc, nm = offspring_counts(params)
    count = iterations_left(iterations, evaluations, nc + nm)
    fitness = np.array(state.fitness, dtype=np.float64)
    if params.selection == "tournament" or not state.initialised or count < 1 or \
            not (fitness[:-1] <= fitness[1:]).all() or \
            problem.row_kernel() is None:  # numpy backend, or a plug-in encoding
        return None
    kernel = problem.row_kernel()[1]
    n, dim = state.X.shape
    X = np.array(state.X, dtype=np.float64, order="C")
    lower, upper = np.ascontiguousarray(state.lower), np.ascontiguousarray(state.upper)
    low, high = -params.extra_range, 1.0 + params.extra_range
    sigma = params.mutation_step * (upper - lower)
    genes = math.ceil(params.mutation_rate * dim)
    roulette = params.selection == "roulette"
    Y, X_keep, f_keep = np.empty((nc + nm, dim)), np.empty((n, dim)), np.empty(n)
    costs, bests = np.empty((count, nc + nm)), np.empty(count)
    worst, none = float(state.worst), np.empty(0)
    for t in range(count):
        # roulette weights in numpy (the C library's exp), their running sum
        cumulative = np.cumsum(roulette_weights(fitness, worst, params.selection_pressure)) \
            if roulette else none
        finite, merged = _ga_generation(X, fitness, cumulative, roulette, nm, genes, low,
                                        high - low, sigma, lower, upper, rng, kernel, costs[t],
                                        Y, X_keep, f_keep)
        if not finite:
            raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
        worst = max(worst, merged)  # WorstCost, the running max of the finite costs
        bests[t] = fitness[0]
    state = evolve(state, X=X, fitness=fitness, worst=worst, iteration=state.iteration + count,
                   best_x=X[0].copy(), best_f=float(fitness[0]))
    return state, costs.reshape(-1), np.full(count, nc + nm, dtype=np.int64), bests
