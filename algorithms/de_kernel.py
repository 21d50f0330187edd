"""Compiled inner loops of DE/rand/1/bin (``algorithms/de.py``), one pass each, no temporaries.

Each is tested bit for bit against the readable numpy reference it replaces
(``de.trial_vectors_reference``, ``de.distinct_others_reference``, ``de.settle_reference``,
``de.binomial_mask_reference``): the same float operations in the same order, and the random
numbers drawn by the caller with numpy.
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.numpy_float import copy_row, np_clip
from uavbench.algorithms.uniform import _fill_words, below
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import (
    BLOCK,
    block_scratch,
    price_rows,
    unowned,
    unowned_kernel,
    unowned_work,
)


@njit(cache=True, inline="always")
def _mutant(X, a, b, c, beta, lower, upper, d):
    """Coordinate d of the mutation y = x_a + beta (x_b - x_c), clipped to the box
    (np.minimum(np.maximum(y, lower), upper): numpy returns the second operand, the bound,
    on a tie: -0.0 vs 0.0)."""
    return np_clip(X[a, d] + beta * (X[b, d] - X[c, d]), lower[d], upper[d])


@njit(cache=True, inline="always")
def _trial_row(X, i, donors, scale, cross, lower, upper, U, row):
    """U[row] = target i's trial against X (``de.trial_vectors_reference``' operations);
    False if a coordinate is not finite."""
    a, b, c = donors[i, 0], donors[i, 1], donors[i, 2]
    finite = True
    for d in range(X.shape[1]):
        y = _mutant(X, a, b, c, scale[i, d], lower, upper, d)
        # binomial crossover with the target
        u = y if cross[i, d] else X[i, d]
        U[row, d] = u
        finite &= np.isfinite(u)  # no branch: the row's loop vectorises (4x faster)
    return finite


@njit(cache=True)
def trial_kernel(X, start, stop, donors, scale, cross, lower, upper):
    """Trials of targets start..stop-1: y = x_a + beta o (x_b - x_c), clipped; binomial mix."""
    U = np.empty((stop - start, X.shape[1]))
    for i in range(start, stop):
        _trial_row(X, i, donors, scale, cross, lower, upper, U, i - start)
    return U


@njit(cache=True)
def skip_taken(draws):
    """Shift draw j of row i past i and the row's earlier values, in ascending order.

    ``draws`` (n, k): draw j uniform in {0..n-2-j}; returns (n, k) distinct values != i.
    """
    n, k = draws.shape
    out = np.empty((n, k), dtype=np.int64)
    if k == 3:  # DE/rand/1's donors: the same steps, the sorted values in registers
        return _skip_three(draws, out)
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
def _skip_three(draws, out):
    """``skip_taken`` for k = 3, its loop unrolled: the row's values so far (i, then the
    draws) held sorted in locals instead of an array (500 rows: 1.8 against 5.5 us)."""
    for i in range(draws.shape[0]):
        a = draws[i, 0]
        a += a >= i
        s0, s1 = min(i, a), max(i, a)
        b = draws[i, 1]
        b += b >= s0
        b += b >= s1
        t0, t1, t2 = min(s0, b), min(max(s0, b), s1), max(s1, b)
        c = draws[i, 2]
        c += c >= t0
        c += c >= t1
        c += c >= t2
        out[i, 0], out[i, 1], out[i, 2] = a, b, c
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
            copy_row(P, start + i, U, i)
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


@njit(cache=True)
def raw_generation(words, buffer, n, dim):
    """A generation's draws, in numpy's order (``de.draw_generation_numpy``'s), made here on
    the generator's words (``uniform.stream``), before they become beta and the mask: the
    donors (their three columns of integers, shifted by ``skip_taken``), beta's U (N, D),
    the crossover's U (N, D) and j_rand (N,)."""
    draws = np.empty((n, 3), dtype=np.int64)
    for j in range(3):  # column j: n draws from the n - 1 - j candidates left
        for i in range(n):
            draws[i, j] = below(words, buffer, n - 1 - j)
    uniforms, j_rand = np.empty((2, n, dim)), np.empty(n, np.int64)
    _fill_words(uniforms.reshape(-1), words)  # beta's N x D, then the crossover's: one fill
    beta_u, cross_u = uniforms[0], uniforms[1]
    for i in range(n):
        j_rand[i] = below(words, buffer, dim)
    return skip_taken(draws), beta_u, cross_u, j_rand


@njit(cache=True)
def drawn_generation(words, buffer, n, dim, scale_min, scale_max, rate):
    """``de.draw_generation_numpy`` with its draws made here (``raw_generation``): (donors,
    beta = low + (high - low) U (N, D), the crossover mask)."""
    donors, scale, U, j_rand = raw_generation(words, buffer, n, dim)
    width = scale_max - scale_min
    for i in range(n):
        for d in range(dim):
            scale[i, d] = scale_min + width * scale[i, d]
    return donors, scale, mask_kernel(U, rate, j_rand)


@njit(cache=True, inline="always")
def _drawn_row(X, i, donors, beta_u, beta_min, beta_width, cross_u, rate, j_rand, lower,
               upper, U, row):
    """``_trial_row`` on the generation's draws as drawn (``raw_generation``): beta =
    beta_min + beta_width u and the mask u <= CR or d = j_rand, formed as each coordinate
    is built (the float operations of ``drawn_generation`` and ``mask_kernel``, without
    their two passes over N x D arrays); False if a coordinate is not finite."""
    a, b, c, jr = donors[i, 0], donors[i, 1], donors[i, 2], j_rand[i]
    finite = True
    for d in range(X.shape[1]):
        y = _mutant(X, a, b, c, beta_min + beta_width * beta_u[i, d], lower, upper, d)
        u = y if (cross_u[i, d] <= rate) | (d == jr) else X[i, d]
        U[row, d] = u
        finite &= np.isfinite(u)
    return finite


@njit(cache=True, inline="always")
def _waits(donors, t, before):
    """Whether target t has a donor among the targets before..t-1: one that may yet be
    replaced before t's turn, while those targets are not settled."""
    late = False
    for k in range(donors.shape[1]):
        late |= donors[t, k] >= before and donors[t, k] < t
    return late


@njit(cache=True)
def in_place_terrain_sweep(X, J, donors, beta_u, beta_min, beta_width, cross_u, rate, j_rand,
                           lower, upper, strict, best_x, best_f, kernel):
    """One in-place generation (YPEA107's target loop) priced in blocks, in place, on the
    generation's draws as ``raw_generation`` makes them (beta and the mask formed row by
    row, ``_drawn_row``).

    The sequential loop: target i's trial is built from the population as targets 0..i-1
    left it (``trial_kernel``'s operations), priced, and replaces the target on a strict
    "<" (or "<="); the best so far follows every trial that beats it (strict "<").

    Blocked without waste: in a block of ``BLOCK`` targets, a trial whose donors are all
    outside the block's earlier targets sees the same rows whatever those targets do (rows
    before the block are settled, row i and the later rows are not replaced before i), so
    it is built and priced with the block (``price_rows``) before any of them settles.
    A trial with such a donor waits for its turn. It is then built with every later
    waiting trial of the block whose donors in the block all come before it (those are
    settled by then), and they are priced together: a wave. Every row is priced once,
    alone, so the costs and the population are the sequential loop's (tested against the
    speculative ``de.ask``/``de.tell``), with nothing discarded. Returns (costs, best_f,
    whether every trial was finite); ``best_x`` is updated in place.
    """
    n, dim = X.shape
    x, y, z, out, work = block_scratch(dim)
    U, costs, priced = np.empty((BLOCK, dim)), np.empty(n), np.empty(BLOCK)
    # per target of the block: whether its trial waits, and its row of U once built
    waiting, slot = np.empty(BLOCK, dtype=np.bool_), np.empty(BLOCK, dtype=np.int64)
    best_f, finite = _in_place_blocks(X, J, donors, beta_u, beta_min, beta_width, cross_u,
                                      rate, j_rand, lower, upper, strict, best_x, best_f,
                                      kernel, x, y, z, out, work, U, costs, priced, waiting,
                                      slot)
    return costs, best_f, finite


@njit(cache=True)
def _in_place_blocks(X, J, donors, beta_u, beta_min, beta_width, cross_u, rate, j_rand, lower,
                     upper, strict, best_x, best_f, kernel, x, y, z, out, work, U, costs,
                     priced, waiting, slot):
    """``in_place_terrain_sweep``'s blocks and waves on ``unowned`` views of the arguments
    (the caller holds them: a wave's pricing counts no references), its scratch arrays
    given: (best_f, whether every trial was finite), the costs into ``costs``."""
    n, dim = X.shape
    X, J, donors, beta_u, cross_u, j_rand, lower, upper, best_x = unowned(X), unowned(J), \
        unowned(donors), unowned(beta_u), unowned(cross_u), unowned(j_rand), unowned(lower), \
        unowned(upper), unowned(best_x)
    x, y, z, out, work, U, costs, priced, waiting, slot = unowned(x), unowned(y), \
        unowned(z), unowned(out), unowned_work(work), unowned(U), unowned(costs), \
        unowned(priced), unowned(waiting), unowned(slot)
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = unowned_kernel(kernel)
    for b in range(0, n, BLOCK):
        m = min(BLOCK, n - b)
        # the block's independent trials, built now (the others wait for their turn)
        rows = 0
        for j in range(m):
            waiting[j] = _waits(donors, b + j, b)
            if not waiting[j]:
                if not _drawn_row(X, b + j, donors, beta_u, beta_min, beta_width, cross_u,
                                  rate, j_rand, lower, upper, U, rows):
                    return best_f, False
                slot[j] = rows
                rows += 1
        # ... priced together
        if rows:
            price_rows(U[:rows], priced[:rows], x[:rows], y[:rows], z[:rows], out[:rows],
                       work, spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y,
                       variant, H, threats, zmin, zmax, cp)
        # the targets in turn
        for j in range(m):
            t = b + j
            if waiting[j]:  # a wave: this trial and the later ones that need no target from t on
                first = rows
                for i in range(j, m):
                    if waiting[i] and not _waits(donors, b + i, t):
                        if not _drawn_row(X, b + i, donors, beta_u, beta_min, beta_width,
                                          cross_u, rate, j_rand, lower, upper, U, rows):
                            return best_f, False
                        waiting[i] = False
                        slot[i] = rows
                        rows += 1
                w = rows - first
                price_rows(U[first:rows], priced[first:rows], x[:w], y[:w], z[:w], out[:w],
                           work, spherical, start, end, ncols, nrows, zlo, zhi,
                           azimuth_from_y, variant, H, threats, zmin, zmax, cp)
            s = slot[j]
            f = priced[s]
            costs[t] = f
            # greedy selection, in place
            if f < J[t] or (not strict and f <= J[t]):
                copy_row(X, t, U, s)
                J[t] = f
            # the best solution, strict "<"
            if f < best_f:
                best_f = f
                for d in range(dim):
                    best_x[d] = U[s, d]
    return best_f, True


@njit(cache=True)
def in_place_terrain_run(X, J, lower, upper, strict, best_x, best_f, kernel, words, buffer,
                         iterations, scale_min, scale_max, rate):
    """``iterations`` in-place generations in one loop, in place, each ``de.sweep``'s: the
    generation's randoms (``raw_generation``, on the generator's words and 32-bit buffer,
    ``uniform.stream``), then ``in_place_terrain_sweep``.

    Returns (best_f, done, finite, costs (done, N), bests (done,)), ``bests`` the best cost
    after each generation; ``finite`` False when a trial held a non-finite value (that
    generation is not returned: the caller refuses it, as ``evaluate`` does).
    """
    n, dim = X.shape
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    width = scale_max - scale_min
    for t in range(iterations):
        # the generation's donors and uniforms, drawn up front
        donors, beta_u, cross_u, j_rand = raw_generation(words, buffer, n, dim)
        # the sequential target loop, priced in blocks
        f, best_f, finite = in_place_terrain_sweep(X, J, donors, beta_u, scale_min, width,
                                                   cross_u, rate, j_rand, lower, upper,
                                                   strict, best_x, best_f, kernel)
        if not finite:
            return best_f, t, False, costs[:t], bests[:t]
        costs[t, :] = f
        bests[t] = best_f
    return best_f, iterations, True, costs, bests
