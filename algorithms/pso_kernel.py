"""The asynchronous global best of ``algorithms/pso.py`` as one compiled particle loop.

The reference's particle-by-particle loop (SPSO_MAIN.m; docs/fidelity.md §S1-§S7): particle
i moves with the global best left by particles 0..i-1 (eqs. 15-18), is priced at once,
then updates its personal best (eq. 19, strict "<") and the global best (strict "<"). The
speculative batched update in ``pso.py`` computes the same numbers from swarm-wide numpy
operations, but evaluates and discards the rows moved after each improvement; this loop
prices each particle exactly once, through a problem's compiled one-row cost
(``problem.row_kernel()``: ``problems.terrain.kernel.decode_rows`` and ``price_until``).

Bit-identical to ``pso.move``: the same float operations in the same order (numpy's
``c1 * R1 * (Xp - X)`` is ``(c1 R1)(Xp - X)``; the clips of eqs. (16c), (18c) are numpy's
(``numpy_float.np_clip``),
``np.minimum(a, b)`` is ``a if a <= b else b``, signed zeros included), and the same random
matrices R1, R2, drawn once per iteration by the caller. Tested against the speculative path.
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.fermat_weber_kernel import elite_median
from uavbench.algorithms.numpy_float import copy_row, np_clip
from uavbench.algorithms.uniform import _fill_words
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import (
    BLOCK,
    block_scratch,
    decode_rows,
    price_rows,
    price_until,
    rows_finite,
    unowned,
    unowned_kernel,
    unowned_work,
)


@njit(cache=True)
def _move(xi, vi, xpi, r1, r2, gi, w, c1, c2, vmax, lo, hi, mirror):
    """One coordinate's move, eqs. (15)-(18): its new (velocity, position)."""
    # velocity update, eq. (15): ((w v + (c1 r1)(xp - x)) + (c2 r2)(g - x))
    v = w * vi + (c1 * r1) * (xpi - xi) + (c2 * r2) * (gi - xi)
    # velocity clamp, eq. (16)
    v = np_clip(v, -vmax, vmax)
    # position update, eq. (17); bounds, eq. (18) ("mirror": negate v when outside)
    xn = xi + v
    if mirror and (xn < lo or xn > hi):
        v = -v
    return v, np_clip(xn, lo, hi)


@njit(cache=True)
def tiles(attractor, vmax, lower, upper, rows):
    """attractor, vmax, lower and upper, each repeated ``rows`` times: the rows of a (4,
    rows * D) array, each coordinate's values in a flat pass over ``rows`` particles."""
    dim = attractor.shape[0]
    out = np.empty((4, rows * dim))
    for r in range(rows):
        for d in range(dim):
            k = r * dim + d
            out[0, k], out[1, k], out[2, k], out[3, k] = attractor[d], vmax[d], lower[d], \
                upper[d]
    return out


@njit(cache=True)
def _move_flat(X, V, Xp, R1, R2, tiled, w, c1, c2, mirror, first, rows, Xo, Vo, first_out):
    """Particles first..first + rows - 1 moved (``_move``, eqs. 15-18) into rows first_out..
    of other arrays Xo, Vo, as one flat pass over their rows x D coordinates with ``tiled``
    = ``tiles(attractor, vmax, lower, upper, >= rows)``. The compiler vectorises the flat
    pass behind one overlap test of its arrays; the loop over rows, then coordinates, tested
    them again for every row (500 x 30 moves on the 2-core AMD VM: 2.2 against 3.3 ns a
    coordinate, medians). Every array C-contiguous; Xo, Vo apart from the others (in place:
    ``_move_flat_in_place``)."""
    dim = X.shape[1]
    s, e, o = first * dim, (first + rows) * dim, first_out * dim
    x, v, xp = X.reshape(-1)[s:e], V.reshape(-1)[s:e], Xp.reshape(-1)[s:e]
    r1, r2 = R1.reshape(-1)[s:e], R2.reshape(-1)[s:e]
    xo, vo = Xo.reshape(-1)[o:o + e - s], Vo.reshape(-1)[o:o + e - s]
    attractor, vmax, lower, upper = tiled[0], tiled[1], tiled[2], tiled[3]
    for j in range(e - s):
        vo[j], xo[j] = _move(x[j], v[j], xp[j], r1[j], r2[j], attractor[j], w, c1, c2,
                             vmax[j], lower[j], upper[j], mirror)


@njit(cache=True)
def _move_flat_in_place(X, V, Xp, R1, R2, tiled, w, c1, c2, mirror, first, rows):
    """``_move_flat`` into X, V themselves. Each coordinate is read and written through the
    same view: two views of the same memory would fail the vectorised loop's overlap test
    and leave it to the scalar one."""
    dim = X.shape[1]
    s, e = first * dim, (first + rows) * dim
    x, v, xp = X.reshape(-1)[s:e], V.reshape(-1)[s:e], Xp.reshape(-1)[s:e]
    r1, r2 = R1.reshape(-1)[s:e], R2.reshape(-1)[s:e]
    attractor, vmax, lower, upper = tiled[0], tiled[1], tiled[2], tiled[3]
    for j in range(e - s):
        v[j], x[j] = _move(x[j], v[j], xp[j], r1[j], r2[j], attractor[j], w, c1, c2,
                           vmax[j], lower[j], upper[j], mirror)


@njit(cache=True)
def async_terrain_sweep(X, V, Xp, Jp, R1, R2, attractor, best_f, w, c1, c2, vmax, lower,
                        upper, mirror, fitness, kernel):
    """Move and price particles 0..N-1 in turn, in place; returns (best_f, index or -1).

    ``attractor`` is updated in place to the new global best; the index is that of the
    last particle that improved it (-1: none did). ``fitness`` receives every row's cost.

    Each particle moves with the global best of its turn and is priced once. In blocks of
    ``BLOCK``: the block is moved with the current best and priced in order in one pass
    (``kernel.price_until``) up to the first row that beats the best; that row becomes the
    best and the rest of the block moves again from its own unchanged (x, v, x_p) with the
    new one before its pricing goes on. So nothing is priced twice or thrown away, and the
    numbers are those of the particle-by-particle loop (``pso.py``'s asynchronous update).
    """
    n, dim = X.shape
    x, y, z, out, work = block_scratch(dim)
    Xb, Vb = np.empty((BLOCK, dim)), np.empty((BLOCK, dim))
    return _async_blocks(X, V, Xp, Jp, R1, R2, attractor, best_f, w, c1, c2, vmax, lower,
                         upper, mirror, fitness, kernel, x, y, z, out, work, Xb, Vb)


@njit(cache=True)
def _async_blocks(X, V, Xp, Jp, R1, R2, attractor, best_f, w, c1, c2, vmax, lower, upper,
                  mirror, fitness, kernel, x, y, z, out, work, Xb, Vb):
    """``async_terrain_sweep``'s blocks on ``unowned`` views of the arguments (the caller
    holds them: a restart's pricing counts no references), its scratch arrays given."""
    n, dim = X.shape
    X, V, Xp, Jp, R1, R2, attractor, fitness = unowned(X), unowned(V), unowned(Xp), \
        unowned(Jp), unowned(R1), unowned(R2), unowned(attractor), unowned(fitness)
    x, y, z, out, work, Xb, Vb = unowned(x), unowned(y), unowned(z), unowned(out), \
        unowned_work(work), unowned(Xb), unowned(Vb)
    # the problem's cost arguments, named: an inlined cost function takes no *args
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = unowned_kernel(kernel)
    improved = -1
    tiled = tiles(attractor, vmax, lower, upper, BLOCK)
    for b in range(0, n, BLOCK):
        m = min(BLOCK, n - b)
        # the block's moves, eqs. (15)-(18), with the best so far; their paths
        _move_flat(X, V, Xp, R1, R2, tiled, w, c1, c2, mirror, b, m, Xb, Vb, 0)
        decode_rows(Xb[:m], x[:m], y[:m], z[:m], spherical, start, end, ncols, nrows, zlo, zhi,
                    azimuth_from_y)
        r = 0
        while r < m:
            # priced in order up to the first row that beats the global best
            stop = price_until(x[:m], y[:m], z[:m], out[:m], work, r, best_f, variant, H,
                               threats, zmin, zmax, cp)
            last = min(stop, m - 1)
            for j in range(r, last + 1):  # the particles' turns, in order
                i = b + j
                copy_row(X, i, Xb, j)
                copy_row(V, i, Vb, j)
                f = out[j, 0]
                fitness[i] = f
                # personal best, eq. (19); then the global best, both strict "<"
                if f < Jp[i]:
                    Jp[i] = f
                    copy_row(Xp, i, X, i)
                if f < best_f:
                    best_f = f
                    attractor[:] = Xp[i, :]
                    improved = i
            r = last + 1
            if stop < m:  # row ``stop`` is the new best: the moves from here on go to it
                tiled = tiles(attractor, vmax, lower, upper, BLOCK)
            if stop < m and r < m:  # the rest of the block moves again with the new best
                _move_flat(X, V, Xp, R1, R2, tiled, w, c1, c2, mirror, b + r, m - r, Xb, Vb, r)
                decode_rows(Xb[r:m], x[r:m], y[r:m], z[r:m], spherical, start, end, ncols,
                            nrows, zlo, zhi, azimuth_from_y)
    return best_f, improved


@njit(cache=True)
def sync_terrain_step(X, V, Xp, Jp, R1, R2, attractor, w, c1, c2, vmax, lower, upper, mirror,
                      kernel, costs):
    """One synchronous iteration, eqs. (15)-(19), in place, priced in blocks: X, V, Xp, Jp
    updated and ``costs`` filled; False (stopped, nothing of the block priced, as
    ``evaluate`` refuses it) when a moved coordinate is not finite.

    ``move_kernel``, the problem's cost and ``improve_kernel`` in one pass: a block of
    ``BLOCK`` particles is moved, priced (``price_rows``, the cost ``evaluate`` computes) and
    its personal bests updated while its rows are still in cache. Every particle moves with
    the same attractor and reads only its own row, so neither the order nor the update in
    place changes a number: the same arrays as ``move``, the problem's ``evaluate`` and
    ``improve_personal_best`` (tested).
    """
    x, y, z, out, work = block_scratch(X.shape[1])
    return _sync_blocks(X, V, Xp, Jp, R1, R2, tiles(attractor, vmax, lower, upper, BLOCK), w,
                        c1, c2, mirror, kernel, costs, x, y, z, out, work)


@njit(cache=True)
def _sync_blocks(X, V, Xp, Jp, R1, R2, tiled, w, c1, c2, mirror, kernel, costs, x, y, z, out,
                 work):
    """``sync_terrain_step``'s blocks on ``unowned`` views of the arguments (the caller
    holds them: a block counts no references), its scratch arrays and ``tiles`` given."""
    n = X.shape[0]
    X, V, Xp, Jp, R1, R2, tiled, costs = unowned(X), unowned(V), unowned(Xp), unowned(Jp), \
        unowned(R1), unowned(R2), unowned(tiled), unowned(costs)
    x, y, z, out, work = unowned(x), unowned(y), unowned(z), unowned(out), unowned_work(work)
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = unowned_kernel(kernel)
    for b in range(0, n, BLOCK):
        m = min(BLOCK, n - b)
        # the block's moves, eqs. (15)-(18), in place
        _move_flat_in_place(X, V, Xp, R1, R2, tiled, w, c1, c2, mirror, b, m)
        if not rows_finite(X, b, b + m):  # the problem refuses non-finite candidates
            return False
        # their costs
        price_rows(X[b:b + m], costs[b:b + m], x[:m], y[:m], z[:m], out[:m], work,
                   spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H,
                   threats, zmin, zmax, cp)
        # personal bests, eq. (19), strict "<"
        for i in range(b, b + m):
            if costs[i] < Jp[i]:
                Jp[i] = costs[i]
                copy_row(Xp, i, X, i)
    return True


@njit(cache=True)
def sync_terrain_sweep(X, V, Xp, Jp, R1, R2, attractor, w, c1, c2, vmax, lower, upper,
                       mirror, kernel):
    """``sync_terrain_step`` on copies: new (X, V, Xp, Jp, costs) and whether every moved
    coordinate was finite (False: nothing priced, as ``evaluate``)."""
    Xn, Vn, Xpn, Jpn, costs = X.copy(), V.copy(), Xp.copy(), Jp.copy(), np.empty(X.shape[0])
    finite = sync_terrain_step(Xn, Vn, Xpn, Jpn, R1, R2, attractor, w, c1, c2, vmax, lower,
                               upper, mirror, kernel, costs)
    return Xn, Vn, Xpn, Jpn, costs, finite


@njit(cache=True)
def first_least(J):
    """``base.first_best``: the first row of least cost (``np.argmin``; no NaN, the runner
    refuses it)."""
    first = 0
    for i in range(1, J.shape[0]):
        if J[i] < J[first]:
            first = i
    return first


@njit(cache=True)
def sync_terrain_run(X, V, Xp, Jp, attractor, w, damping, c1, c2, vmax, lower, upper, mirror,
                     kernel, words, iterations, fwl):
    """``iterations`` synchronous iterations in one loop, in place, each ``pso.sweep``'s: R1,
    R2 drawn as ``draw_pair`` draws them (one fill of the generator's words,
    ``uniform.stream``), ``sync_terrain_step``, the global best (eqs. 11-12,
    ``first_least``) and the attractor, then the inertia damping.

    ``fwl`` = (p, finite pool, Weiszfeld steps, tol, from the previous F): p = 0 is PSO's
    attractor X_G; p > 0 FWL-PSO's F (``fermat_weber_kernel.elite_median``, eqs. 11, 13-14).
    Returns (X, V, Xp, Jp, attractor, first, w, done, finite, costs (done, N), bests
    (done,)): ``first`` the global best's row, ``bests`` J_G after each iteration. The loop
    ends early when a move leaves a non-finite coordinate (``finite`` False, nothing of that
    iteration priced: the caller refuses it, as ``evaluate`` does), or after an iteration
    that priced a NaN (F undefined; the runner refuses the NaN it returns).
    """
    elite_count, finite_only, steps, tol, from_start = fwl
    n, dim = X.shape
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    R = np.empty((2, n, dim))
    first = first_least(Jp)
    for t in range(iterations):
        # this iteration's randoms, R1 then R2 (eq. 15), in ask's order
        _fill_words(R.reshape(-1), words)
        if not sync_terrain_step(X, V, Xp, Jp, R[0], R[1], attractor, w, c1, c2, vmax, lower,
                                 upper, mirror, kernel, costs[t]):
            return X, V, Xp, Jp, attractor, first, w, t, False, costs[:t], bests[:t]
        # elite and global best, eqs. (11)-(12); the attractor, X_G or F
        first = first_least(Jp)
        bests[t] = Jp[first]
        if elite_count == 0:
            attractor = Xp[first].copy()
        else:
            F = elite_median(Jp, Xp, elite_count, finite_only, steps, tol, attractor,
                             from_start)
            if F.size == 0:  # a NaN cost: the runner refuses it
                return X, V, Xp, Jp, attractor, first, w, t + 1, True, costs[:t + 1], \
                    bests[:t + 1]
            attractor = F
        # inertia damping once per iteration (docs/fidelity.md §F11)
        w = w * damping
    return X, V, Xp, Jp, attractor, first, w, iterations, True, costs, bests


@njit(cache=True)
def async_terrain_run(X, V, Xp, Jp, attractor, best_f, w, damping, c1, c2, vmax, lower, upper,
                      mirror, kernel, words, iterations):
    """``iterations`` asynchronous iterations in one loop, in place, each ``pso.sweep``'s: R1,
    R2 drawn as ``draw_pair`` draws them, ``async_terrain_sweep``, the inertia damping.
    Returns (best_f, w, costs (iterations, N), bests (iterations,))."""
    n, dim = X.shape
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    R = np.empty((2, n, dim))
    for t in range(iterations):
        # this iteration's randoms, R1 then R2 (eq. 15), in ask's order
        _fill_words(R.reshape(-1), words)
        best_f, _ = async_terrain_sweep(X, V, Xp, Jp, R[0], R[1], attractor, best_f, w, c1, c2,
                                        vmax, lower, upper, mirror, costs[t], kernel)
        bests[t] = best_f
        # inertia damping once per iteration (docs/fidelity.md §F11)
        w = w * damping
    return best_f, w, costs, bests


@njit(cache=True)
def move_kernel(X, V, Xp, R1, R2, attractor, w, c1, c2, vmax, lower, upper, mirror):
    """``pso.move_reference`` (eqs. 15-18) for a block of particles: new (V, X) arrays."""
    n, dim = X.shape
    Vn, Xn = np.empty((n, dim)), np.empty((n, dim))
    tiled = tiles(attractor, vmax, lower, upper, min(n, BLOCK))
    for b in range(0, n, BLOCK):
        _move_flat(X, V, Xp, R1, R2, tiled, w, c1, c2, mirror, b, min(BLOCK, n - b), Xn, Vn, b)
    return Vn, Xn


@njit(cache=True)
def improve_kernel(Xp, Jp, X, J):
    """``base.improve_personal_best_reference`` (eq. 19, strict "<"): new (Xp, Jp) arrays."""
    n, dim = X.shape
    Xn, Jn = np.empty((n, dim)), np.empty(n)
    for i in range(n):
        if J[i] < Jp[i]:
            Jn[i] = J[i]
            copy_row(Xn, i, X, i)
        else:
            Jn[i] = Jp[i]
            copy_row(Xn, i, Xp, i)
    return Xn, Jn
