"""Compiled passes of ACVDEPSO (``algorithms/acvdepso.py``), one pass each, no temporaries.

Each is tested bit for bit against the readable numpy reference it replaces
(``acvdepso.improve_reference``, ``acvdepso.cauchy_step_reference``): the same float
operations in the same order (``g + lambda (X_U - X_L) o c`` as ``g + ((lambda (X_U - X_L))
c)``; ``np.minimum(np.maximum(y, lo), hi)`` as two selects that return the bound on a tie,
-0.0 vs 0.0 included), and the random numbers drawn by the caller with numpy.
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.de_kernel import mask_kernel, skip_taken, trial_kernel
from uavbench.algorithms.normal import cauchy
from uavbench.algorithms.numpy_float import np_clip
from uavbench.algorithms.pso_kernel import move_kernel
from uavbench.algorithms.uniform import _fill_words, below
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import cost_swarm


@njit(cache=True)
def improve_kernel(X, Y, Xp, Jp, f, move):
    """Personal bests on strict improvement f < J_p (eq. 19); with ``move`` the improved
    rows of the positions X follow (the DE move). Returns (X or an empty array, X_p, J_p,
    the first row of least J_p)."""
    n, dim = Xp.shape
    Xp, Jp = Xp.copy(), Jp.copy()
    Xn = X.copy() if move else np.empty((0, dim))
    first = 0
    for i in range(n):
        if f[i] < Jp[i]:
            Jp[i] = f[i]
            for d in range(dim):
                Xp[i, d] = Y[i, d]
                if move:
                    Xn[i, d] = Y[i, d]
        if Jp[i] < Jp[first]:
            first = i
    return Xn, Xp, Jp, first


@njit(cache=True)
def cauchy_kernel(g, scale, c, lower, upper):
    """g' = clip(g + (scale (X_U - X_L)) o c), one row (1, D)."""
    dim = g.shape[0]
    out = np.empty((1, dim))
    for d in range(dim):
        out[0, d] = np_clip(g[d] + (scale * (upper[d] - lower[d])) * c[d], lower[d], upper[d])
    return out


@njit(cache=True)
def terrain_run(X, V, Xp, Jp, best_x, best_f, w, completed, params, vmax, lower, upper,
                kernel, words, buffer, iterations):
    """``iterations`` ACVDEPSO iterations in one loop, each ``ask``/``tell``'s two pairs: the
    population move (odd t: ``pso_kernel.move_kernel`` with R1, R2 drawn as one fill; even
    t: DE/rand/1/bin on the personal bests, the donors, the crossover's U and j_rand drawn
    as ``de.distinct_others`` and ``binomial_mask`` draw them), its costs and
    ``improve_kernel``'s update, g; then the Cauchy step on g (its D variates drawn here),
    its cost, g, and the inertia damping.

    ``params`` = (c1, c2, mirror, damping, F, CR, lambda_0, T_m); ``completed`` the
    iterations done before. Returns (X, V, Xp, Jp, best_x, best_f, w, done, finite, costs
    (done, N + 1), bests (done,)); ``finite`` False when a candidate held a non-finite
    value (that iteration not returned: the caller refuses it, as ``evaluate`` does).
    """
    c1, c2, mirror, damping, de_scale, de_crossover, cauchy_scale, horizon = params
    n, dim = X.shape
    costs, bests = np.empty((iterations, n + 1)), np.empty(iterations)
    R = np.empty((2, n, dim))
    scale = np.full((n, dim), de_scale)
    rand, draws = np.empty((n, dim)), np.empty((n, 3), np.int64)
    jrand, step = np.empty(n, np.int64), np.empty((1, dim))
    c = np.empty(dim)
    for t in range(iterations):
        turn = completed + t + 1  # the iteration in progress, 1-based
        de_move = turn % 2 == 0
        f = costs[t]
        if not de_move:  # the canonical PSO move, eqs. (15)-(18), from g
            _fill_words(R.reshape(-1), words)
            V, U = move_kernel(X, V, Xp, R[0], R[1], best_x, w, c1, c2, vmax, lower, upper,
                               mirror)
        else:  # DE/rand/1/bin on the personal bests, clipped
            for j in range(3):  # de.distinct_others: column j from the n - 1 - j left
                for i in range(n):
                    draws[i, j] = below(words, buffer, n - 1 - j)
            _fill_words(rand.reshape(-1), words)
            for i in range(n):
                jrand[i] = below(words, buffer, dim)
            U = trial_kernel(Xp, 0, n, skip_taken(draws), scale,
                             mask_kernel(rand, de_crossover, jrand), lower, upper)
        if not cost_swarm(U, f[:n], *kernel):
            return X, V, Xp, Jp, best_x, best_f, w, t, False, costs[:t], bests[:t]
        # personal bests, eq. (19); the DE move's accepted trials are positions too
        X_new, Xp, Jp, first = improve_kernel(X, U, Xp, Jp, f[:n], de_move)
        X = X_new if de_move else U
        if Jp[first] < best_f:  # g: the best personal best if strictly better (eqs. 11a, 12)
            best_f = Jp[first]
            best_x = Xp[first].copy()
        # the Cauchy step on g: g' = clip(g + lambda_t (X_U - X_L) o c), kept if better
        lam = cauchy_scale * max(0.0, 1.0 - turn / horizon)
        for d in range(dim):
            c[d] = cauchy(words)
        step[:, :] = cauchy_kernel(best_x, lam, c, lower, upper)
        if not cost_swarm(step, f[n:], *kernel):
            return X, V, Xp, Jp, best_x, best_f, w, t, False, costs[:t], bests[:t]
        if f[n] < best_f:
            best_f = f[n]
            best_x = step[0].copy()
        bests[t] = best_f
        w = w * damping
    return X, V, Xp, Jp, best_x, best_f, w, iterations, True, costs, bests
