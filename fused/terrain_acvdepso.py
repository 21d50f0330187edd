"""ACVDEPSO's iterations on the terrain problem, compiled with its cost (``fused.FUSED``).

The numbers of ``algorithms/acvdepso.py``'s ask/tell, iteration by iteration: odd
iterations move the swarm by the canonical PSO (eqs. 15-18, ``terrain.move_particle``:
numpy's float operations and clips) with the attractor g, even iterations build
DE/rand/1/bin trials on the personal-best archive (donors and the binomial mask drawn as
``de.distinct_others`` and ``de.binomial_mask`` draw them), each swarm is priced as one
block, the personal bests are kept on strict improvement (eq. 19; a DE trial accepted also
becomes the particle's position) and g follows the first least personal best (eqs. 11a,
12); then g is perturbed by the adaptive Cauchy step and kept if strictly better, and w is
damped. The randoms are numba's ``Generator`` draws (numpy's stream: R1 then R2 in one
``random`` call, ``integers``, ``random``, ``standard_cauchy``; the self-check of
``uavbench.numerics`` guards them).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from uavbench.algorithms.base import evolve
from uavbench.fused import Iterations, iterations_left
from uavbench.fused.terrain import (
    binomial_mask,
    clip_one,
    distinct_donors,
    linked_cache,
    move_particle,
)
from uavbench.problems.terrain.kernel import block_scratch, price_blocks, rows_finite

CACHE = linked_cache(__file__)


@njit(cache=CACHE)
def _improve(X, Y, Xp, Jp, f, move):
    """``acvdepso.improve`` in place: the personal bests on strict improvement (eq. 19) and,
    with ``move``, the improved particles' positions; the first row of least J_p."""
    n, dim = Y.shape
    for i in range(n):
        if f[i] < Jp[i]:
            Jp[i] = f[i]
            Xp[i, :] = Y[i, :]
            if move:
                X[i, :] = Y[i, :]
    first = 0  # stable_order(J_p)[0]: np.argmin's first least row, all-inf giving row 0
    for i in range(1, n):
        if Jp[i] < Jp[first]:
            first = i
    return first


@njit(cache=CACHE)
def _acvdepso_run(X, V, Xp, Jp, best_x, best_f, w, damping, c1, c2, vmax, lower, upper,
                  mirror, de_scale, de_crossover, cauchy_scale, horizon, begun, rng, iterations,
                  kernel):
    """``iterations`` iterations from the completed ``begun``, in place: (done, finite,
    best_f, w, costs, bests); ``best_x`` is g throughout (the PSO move's attractor)."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    x, y, z, out, work = block_scratch(dim)
    U = np.empty((n, dim))
    donors, cross = np.empty((n, 3), dtype=np.int64), np.empty((n, dim), dtype=np.bool_)
    g = np.empty((1, dim))
    costs, bests = np.empty((iterations, n + 1)), np.empty(iterations)
    for k in range(iterations):
        t = begun + k + 1  # the iteration in progress, 1-based
        pso_move = t % 2 == 1
        if pso_move:  # odd iteration: the canonical PSO move, eqs. (15)-(18)
            R = rng.random((2, n, dim))  # R1 then R2
            finite = True
            for i in range(n):
                finite = move_particle(X, V, Xp, R[0], R[1], best_x, w, c1, c2, vmax, lower,
                                       upper, mirror, i) and finite
            if not finite:  # the problem refuses a non-finite candidate before pricing any
                return k, False, best_f, w, costs[:k], bests[:k]
            Y = X
        else:  # even iteration: DE/rand/1/bin on the personal-best archive, clipped
            distinct_donors(rng, donors)
            binomial_mask(rng, cross, de_crossover)
            for i in range(n):
                a, b, c = donors[i, 0], donors[i, 1], donors[i, 2]
                for d in range(dim):
                    # mutation y = x_a + F (x_b - x_c), clipped; binomial crossover
                    v = clip_one(Xp[a, d] + de_scale * (Xp[b, d] - Xp[c, d]), lower[d],
                                 upper[d])
                    U[i, d] = v if cross[i, d] else Xp[i, d]
            if not rows_finite(U, 0, n):
                return k, False, best_f, w, costs[:k], bests[:k]
            Y = U
        price_blocks(Y, costs[k, :n], x, y, z, out, work, spherical, start, end, ncols, nrows,
                     zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
        # personal bests (eq. 19; DE: an accepted trial is also the position), then g
        first = _improve(X, Y, Xp, Jp, costs[k, :n], not pso_move)
        if Jp[first] < best_f:
            best_f = Jp[first]
            best_x[:] = Xp[first, :]
        # adaptive Cauchy perturbation of g: g' = clip(g + lambda_t (X_U - X_L) o c)
        lam = cauchy_scale * max(0.0, 1.0 - t / horizon)
        c = rng.standard_cauchy(dim)
        for d in range(dim):
            g[0, d] = clip_one(best_x[d] + lam * (upper[d] - lower[d]) * c[d], lower[d],
                               upper[d])
        if not rows_finite(g, 0, 1):
            return k, False, best_f, w, costs[:k], bests[:k]
        price_blocks(g, costs[k, n:], x, y, z, out, work, spherical, start, end, ncols, nrows,
                     zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
        if costs[k, n] < best_f:  # kept only if strictly better
            best_f = costs[k, n]
            best_x[:] = g[0, :]
        bests[k] = best_f
        # inertia damping once per iteration
        w = w * damping
    return iterations, True, best_f, w, costs, bests


def acvdepso_iterations(params, state, rng: np.random.Generator, problem,
                        iterations: int | None, evaluations: int | None) -> Iterations | None:
    """The fused loop of ACVDEPSO (``algorithms/acvdepso.py``) on a terrain problem: whole
    iterations of N + 1 rows. None before the first ``tell``, between the population move
    and the Cauchy step, or with the numpy cost backend."""
    from uavbench.algorithms.acvdepso import horizon

    n = state.X.shape[0]
    count = iterations_left(iterations, evaluations, n + 1)
    if not state.initialised or state.cauchy_next or count < 1 or \
            problem.row_kernel() is None:  # numpy backend, or a plug-in encoding
        return None
    kernel = problem.row_kernel()[1]
    X, V, Xp, Jp = (np.array(a, dtype=np.float64, order="C") for a in
                    (state.X, state.V, state.Xp, state.Jp))
    best_x = np.array(state.best_x, dtype=np.float64)
    done, finite, best_f, w, costs, bests = _acvdepso_run(
        X, V, Xp, Jp, best_x, float(state.best_f), float(state.w),
        float(params.inertia_damping), float(params.cognitive), float(params.social),
        np.ascontiguousarray(state.vmax), np.ascontiguousarray(state.lower),
        np.ascontiguousarray(state.upper), params.boundary == "mirror",
        float(params.de_scale), float(params.de_crossover), float(params.cauchy_scale),
        int(horizon(params)), int(state.iteration), rng, count, kernel)
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp, best_x=best_x, best_f=float(best_f), w=w,
                   iteration=state.iteration + done, cauchy_next=False, pending_V=None)
    return state, costs.reshape(-1), np.full(done, n + 1, dtype=np.int64), bests
