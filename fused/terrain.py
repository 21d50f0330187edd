"""PSO's and DE's iterations on the terrain problem, compiled with its cost (``fused.FUSED``).

The synchronous update (eqs. 15-19 as matrix equations: PSO) and the asynchronous global
best of the SPSO code (SPSO_MAIN.m: particle i moves with the best left by particles
0..i-1, is priced at once, then updates its personal best and the global best, both strict
"<"). A move reads only the particle's own rows and the attractor, so the asynchronous loop
moves a block of particles with the present attractor and prices them together; the
particles after the first that beats the global best get their pre-move rows back and move
again with the new attractor. DE's in-place replacement
(``algorithms/de.py``) prices its targets in exact groups (``de.exact_group_end``: no trial
of a group reads a target of the same group). Each row is priced exactly once through the
terrain problem's compiled cost (``problems.terrain.kernel.price_blocks``, what
``evaluate`` runs), and no counted row is discarded, where the generic loops price
speculatively.

numba keys its on-disk cache on the defining file alone, and these loops link the cost of
``problems/terrain/kernel.py`` into their machine code. So the cache is used only while this
file is known to have been compiled against the cost's present source: ``cache_is_fresh``
(``numerics.linked``) keeps the sha256 of both sources beside numba's cache and, when it
changes, marks this file modified (its mtime: numba's documented trigger for recompiling a
file's functions). Where the package cannot be written, the loops compile in each process
instead. The other fused
modules, which call this file's helpers (``move_particle``, ``clip_one``, DE's draws), key
theirs on all three sources (``linked_cache``).

The numbers are the generic loops' (``algorithms/pso.py``, ``algorithms/de.py``): R1 then
R2 drawn as ``pso.draw_pair`` draws them, DE's donors, beta and mask as
``de.draw_generation`` does (numba's ``Generator.random`` and ``integers``, numpy's stream;
the self-check of ``uavbench.numerics`` guards it), the float operations in numpy's order
(``c1 * R1 * (Xp - X)`` is ``(c1 R1)(Xp - X)``; the clips are ``np.minimum(np.maximum(..))``,
signed zeros and NaN included), and each row's cost is the one ``evaluate`` gives.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from uavbench.algorithms.base import evolve
from uavbench.fused import Iterations, iterations_left
from uavbench.numerics import linked
from uavbench.problems.terrain import kernel as cost_kernel
from uavbench.problems.terrain.kernel import BLOCK, block_scratch, price_blocks, rows_finite

HERE = Path(__file__).resolve()
LINKED = (HERE, Path(cost_kernel.__file__).resolve())  # the sources this file's loops link


def sources_digest(sources: tuple[Path, ...] = LINKED) -> str:
    """sha256 of the sources a file's loops link: by default this file's and the cost
    kernel's (``numerics.linked``)."""
    return linked.sources_digest(sources)


def cache_is_fresh(stamp: Path | None = None, source: Path = HERE,
                   sources: tuple[Path, ...] = LINKED) -> bool:
    """``numerics.linked.cache_is_fresh`` for this file's loops (a test passes another
    ``stamp`` and ``source``; ``linked_cache``, another fused module's ``sources``)."""
    stamp = stamp or HERE.parent / "__pycache__" / f"{HERE.stem}.sources.sha256"
    return linked.cache_is_fresh(stamp, source, sources)


def linked_cache(module_file: str, *more: Path) -> bool:
    """``cache_is_fresh`` for another fused module whose loops call this file's compiled
    helpers and the cost kernel (and ``more`` files): its own stamp, its mtime moved on
    when any of the sources changes."""
    return linked.linked_cache(module_file, *LINKED, *more)


CACHE = cache_is_fresh()


@njit(cache=CACHE)
def clip_one(x, lo, hi):
    """np.minimum(np.maximum(x, lo), hi) for one float: NaN propagates, a tie keeps the bound."""
    y = x if (x != x) | (lo < x) else lo
    return y if (y != y) | (y < hi) else hi


@njit(cache=CACHE, inline="always")  # inlined: the coordinates loop vectorises in its callers
def move_particle(X, V, Xp, R1, R2, attractor, w, c1, c2, vmax, lower, upper, mirror, i):
    """Particle i's move in place, eqs. (15)-(18); False if a coordinate is not finite.

    Written without a branch in the coordinates' loop (selects, and the finite test
    accumulated), which the compiler can vectorise: the same values as the tests it
    replaces."""
    finite = True
    for d in range(X.shape[1]):
        xi = X[i, d]
        # velocity update, eq. (15): ((w v + (c1 r1)(xp - x)) + (c2 r2)(g - x))
        v = w * V[i, d] + (c1 * R1[i, d]) * (Xp[i, d] - xi) + (c2 * R2[i, d]) * (attractor[d] - xi)
        # velocity clamp, eq. (16)
        v = clip_one(v, -vmax[d], vmax[d])
        # position update, eq. (17); bounds, eq. (18) ("mirror": negate v when outside)
        xn = xi + v
        if mirror:
            v = -v if (xn < lower[d]) | (xn > upper[d]) else v
        xn = clip_one(xn, lower[d], upper[d])
        V[i, d], X[i, d] = v, xn
        finite &= np.isfinite(xn)
    return finite


@njit(cache=CACHE)
def pso_step(X, V, Xp, Jp, attractor, w, c1, c2, vmax, lower, upper, mirror, rng, costs,
             scratch, kernel):
    """One synchronous PSO iteration in place up to the personal bests: R1 then R2 drawn
    (eq. 15) as ``pso.draw_pair`` draws them, every particle moved (eqs. 15-18), the swarm
    priced into ``costs``, the personal bests kept (eq. 19, strict "<"). False, nothing
    priced, where a moved particle is not finite (the problem refuses it)."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    x, y, z, out, work = scratch
    n, dim = X.shape
    R = rng.random((2, n, dim))
    finite = True
    for i in range(n):
        finite = move_particle(X, V, Xp, R[0], R[1], attractor, w, c1, c2, vmax, lower,
                               upper, mirror, i) and finite
    if not finite:
        return False
    price_blocks(X, costs, x, y, z, out, work, spherical, start, end, ncols, nrows,
                 zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
    for i in range(n):
        if costs[i] < Jp[i]:
            Jp[i] = costs[i]
            Xp[i, :] = X[i, :]
    return True


@njit(cache=CACHE)
def _sync_run(X, V, Xp, Jp, attractor, w, damping, c1, c2, vmax, lower, upper, mirror, rng,
              iterations, kernel):
    """``iterations`` synchronous iterations in place: (done, finite, w, costs, bests)."""
    n, dim = X.shape
    scratch = block_scratch(dim)
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    for t in range(iterations):
        # move, price, personal bests (eqs. 15-19)
        if not pso_step(X, V, Xp, Jp, attractor, w, c1, c2, vmax, lower, upper, mirror, rng,
                        costs[t], scratch, kernel):
            return t, False, w, costs[:t], bests[:t]
        # global best, eqs. (11a), (12): the first row of least cost; it is the attractor
        first = np.argmin(Jp)
        bests[t] = Jp[first]
        attractor[:] = Xp[first, :]
        # inertia damping once per iteration
        w = w * damping
    return iterations, True, w, costs, bests


@njit(cache=CACHE)
def _async_run(X, V, Xp, Jp, attractor, best_f, w, damping, c1, c2, vmax, lower, upper,
               mirror, rng, iterations, kernel):
    """``iterations`` asynchronous iterations in place: (done, finite, best_f, w, costs,
    bests); ``attractor`` is the global best X_G throughout.

    Particle i moves with the best left by particles 0..i-1 and is priced before i + 1
    moves. A move reads only the particle's own rows and the attractor, so the particles
    from i are moved together with the present attractor, a block at a time, and priced as
    one block; the particles up to and including the first that beats the global best are
    what the particle-by-particle loop gives, and those after it get their pre-move X and
    V back and move again, from the next block, with the new attractor (their costs are
    dropped: a new global best is rare, and one priced block links the cost kernel once,
    where pricing up to the first beater, ``kernel.price_until``, would compile it again).
    Every particle's kept cost is priced once."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    x, y, z, out, work = block_scratch(dim)
    X0, V0, f = np.empty((BLOCK, dim)), np.empty((BLOCK, dim)), np.empty(BLOCK)
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    for t in range(iterations):
        # this iteration's randoms, R1 then R2 (eq. 15), drawn once before the turns
        R = rng.random((2, n, dim))
        first = 0
        while first < n:  # the particles' turns, in order, a block at a time
            m = min(BLOCK, n - first)
            for g in range(m):  # the block's moves with the present attractor
                i = first + g
                X0[g, :], V0[g, :] = X[i, :], V[i, :]
                if not move_particle(X, V, Xp, R[0], R[1], attractor, w, c1, c2, vmax, lower,
                                     upper, mirror, i):
                    if g == 0:  # the problem refuses a non-finite candidate
                        return t, False, best_f, w, costs[:t], bests[:t]
                    X[i, :], V[i, :] = X0[g, :], V0[g, :]
                    m = g  # priced from the next block, with its own attractor
                    break
            price_blocks(X[first:first + m], f[:m], x, y, z, out, work, spherical, start, end,
                         ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats, zmin,
                         zmax, cp)
            kept = m
            for g in range(m):
                i = first + g
                costs[t, i] = f[g]
                # personal best, eq. (19); then the global best, both strict "<"
                if f[g] < Jp[i]:
                    Jp[i] = f[g]
                    Xp[i, :] = X[i, :]
                if f[g] < best_f:
                    best_f = f[g]
                    attractor[:] = Xp[i, :]
                    kept = g + 1  # the particles after it move again with the new best
                    break
            for g in range(kept, m):  # moved with the old attractor: undone
                X[first + g, :], V[first + g, :] = X0[g, :], V0[g, :]
            first += kept
        bests[t] = best_f
        # inertia damping once per iteration
        w = w * damping
    return iterations, True, best_f, w, costs, bests


def pso_iterations(params, state, rng: np.random.Generator, problem, iterations: int | None,
                   evaluations: int | None) -> Iterations | None:
    """The fused loop of PSO and SPSO (``algorithms/pso.py``'s update) on a terrain problem;
    None before the first ``tell``, mid-iteration or with the numpy cost backend."""
    n = state.X.shape[0]
    count = iterations_left(iterations, evaluations, n)
    if not state.initialised or state.cursor != 0 or count < 1 or \
            problem.row_kernel() is None:  # numpy backend, or a plug-in encoding
        return None
    kernel = problem.row_kernel()[1]
    X, V, Xp, Jp = (np.array(a, dtype=np.float64, order="C") for a in
                    (state.X, state.V, state.Xp, state.Jp))
    attractor = np.array(state.attractor, dtype=np.float64)
    common = (float(params.inertia_damping), float(params.cognitive), float(params.social),
              np.ascontiguousarray(state.vmax), np.ascontiguousarray(state.lower),
              np.ascontiguousarray(state.upper), params.boundary == "mirror", rng, count, kernel)
    if params.gbest_update == "synchronous":
        done, finite, w, costs, bests = _sync_run(X, V, Xp, Jp, attractor, float(state.w),
                                                  *common)
        best_f = float(bests[-1]) if done else float(state.best_f)
    else:
        done, finite, best_f, w, costs, bests = _async_run(
            X, V, Xp, Jp, attractor, float(state.best_f), float(state.w), *common)
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp, best_x=attractor.copy(), best_f=float(best_f),
                   attractor=attractor, w=w, iteration=state.iteration + done, pending_V=None)
    return state, costs.reshape(-1), np.full(done, n, dtype=np.int64), bests


@njit(cache=CACHE)
def distinct_donors(rng, donors):
    """``de.distinct_others(rng, n, 3)`` into donors (N, 3): three ``integers`` draws over
    the swarm, each value shifted past the indices already taken in ascending order."""
    n = donors.shape[0]
    taken = np.empty(4, dtype=np.int64)
    for j in range(3):  # donor j from the n - 1 - j candidates left
        r = rng.integers(0, n - 1 - j, size=n)
        for i in range(n):
            # the indices taken so far (i, then donors 0..j-1), in ascending order
            taken[0] = i
            for k in range(j):  # insertion into the ascending list
                v, h = donors[i, k], k + 1
                while h > 0 and taken[h - 1] > v:
                    taken[h] = taken[h - 1]
                    h -= 1
                taken[h] = v
            v = r[i]
            for k in range(j + 1):  # each skip may expose the next
                if v >= taken[k]:
                    v += 1
            donors[i, j] = v


@njit(cache=CACHE)
def binomial_mask(rng, cross, rate):
    """``de.binomial_mask(rng, N, D, rate)`` into cross (N, D): U[0, 1) <= CR, then j_rand
    forced (docs/fidelity.md §D1)."""
    n, dim = cross.shape
    R = rng.random((n, dim))
    for i in range(n):
        for d in range(dim):
            cross[i, d] = R[i, d] <= rate
    forced = rng.integers(0, dim, size=n)
    for i in range(n):
        cross[i, forced[i]] = True


@njit(cache=CACHE)
def de_draws(rng, donors, scale, cross, scale_min, scale_range, rate):
    """One generation's randoms into donors (N, 3), scale (N, D) and cross (N, D), drawn
    as ``de.draw_generation`` draws them: the donors, then beta = beta_min + (beta_max -
    beta_min) U[0, 1) (YPEA107), then the binomial mask."""
    n, dim = scale.shape
    distinct_donors(rng, donors)
    R = rng.random((n, dim))
    for i in range(n):
        for d in range(dim):
            scale[i, d] = scale_min + scale_range * R[i, d]
    binomial_mask(rng, cross, rate)


@njit(cache=CACHE)
def _group_end(donors, start):
    """``de.exact_group_end``: the first target after ``start`` with a donor among the
    targets start .. itself - 1, else N; at most ``BLOCK`` targets (one priced block)."""
    n = donors.shape[0]
    for i in range(start + 1, min(n, start + BLOCK)):
        for k in range(3):
            if start <= donors[i, k] < i:
                return i
    return min(n, start + BLOCK)


@njit(cache=CACHE)
def _de_run(X, J, best_x, best_f, scale_min, scale_range, rate, strict, lower, upper, rng,
            iterations, kernel):
    """``iterations`` generations of DE/rand/1/bin with in-place replacement, in place:
    (done, finite, best_f, costs, bests).

    Each generation's randoms first (``de_draws``), then the targets in exact groups
    (``de.exact_group_end``: no trial of a group reads a target of the same group, so its
    trials are what the target-by-target loop builds): the group's mutants clipped to the
    box and crossed with their targets (docs/fidelity.md §D1), priced as one block, then
    selected in order (strict "<" or "<=") with the best so far (strict "<"). Nothing is
    priced twice and nothing is discarded."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    x, y, z, out, work = block_scratch(dim)
    donors = np.empty((n, 3), dtype=np.int64)
    scale, cross = np.empty((n, dim)), np.empty((n, dim), dtype=np.bool_)
    U = np.empty((BLOCK, dim))
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    for t in range(iterations):
        de_draws(rng, donors, scale, cross, scale_min, scale_range, rate)
        first = 0
        while first < n:
            stop = _group_end(donors, first)
            m = stop - first
            for g in range(m):
                i = first + g
                a, b, c = donors[i, 0], donors[i, 1], donors[i, 2]
                for d in range(dim):
                    # mutation y = x_a + beta o (x_b - x_c), clipped; binomial crossover
                    v = clip_one(X[a, d] + scale[i, d] * (X[b, d] - X[c, d]), lower[d], upper[d])
                    U[g, d] = v if cross[i, d] else X[i, d]
            if not rows_finite(U, 0, m):  # the problem refuses a non-finite trial
                return t, False, best_f, costs[:t], bests[:t]
            f = costs[t, first:stop]
            price_blocks(U[:m], f, x, y, z, out, work, spherical, start, end, ncols, nrows,
                         zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
            for g in range(m):
                i = first + g
                # greedy selection in place; the best so far (strict "<")
                if f[g] < J[i] if strict else f[g] <= J[i]:
                    X[i, :] = U[g, :]
                    J[i] = f[g]
                if f[g] < best_f:
                    best_f = f[g]
                    best_x[:] = U[g, :]
            first = stop
        bests[t] = best_f
    return iterations, True, best_f, costs, bests


def de_iterations(params, state, rng: np.random.Generator, problem, iterations: int | None,
                  evaluations: int | None) -> Iterations | None:
    """The fused loop of DE's in-place replacement (``algorithms/de.py``) on a terrain
    problem: each generation's randoms drawn as ``de.draw_generation`` draws them, then
    the targets in exact groups, each trial priced once (nothing discarded). None for the
    generational reading, mid-generation, before the first ``tell`` or with the numpy cost."""
    n = state.X.shape[0]
    count = iterations_left(iterations, evaluations, n)
    if params.replacement != "in_place" or not state.initialised or state.cursor != 0 or \
            count < 1 or problem.row_kernel() is None:  # numpy backend, or a plug-in encoding
        return None
    kernel = problem.row_kernel()[1]
    X, J = np.array(state.X, dtype=np.float64, order="C"), np.array(state.fitness, dtype=np.float64)
    best_x = np.array(state.best_x, dtype=np.float64)
    done, finite, best_f, costs, bests = _de_run(
        X, J, best_x, float(state.best_f), float(params.scale_min),
        float(params.scale_max - params.scale_min), float(params.crossover_rate),
        params.selection == "strict", np.ascontiguousarray(state.lower),
        np.ascontiguousarray(state.upper), rng, count, kernel)
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    state = evolve(state, X=X, fitness=J, best_x=best_x, best_f=float(best_f),
                   iteration=state.iteration + done, cursor=0, donors=None, scale=None,
                   cross=None, pending=None)
    return state, costs.reshape(-1), np.full(done, n, dtype=np.int64), bests
