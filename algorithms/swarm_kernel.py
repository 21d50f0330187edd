"""LL-PSO's and TPCSO's generations (``algorithms/llso.py``, ``algorithms/tpcso.py``) as
compiled passes over the particles that learn.

Both move a particle towards two exemplars with one rule, ``learn_row``: v <- r1 o v +
r2 o (x_1 - x) + phi r3 o (x_2 - x), x <- clip(x + v) (docs/fidelity.md §L2, §T2). LL-PSO's
``level_move`` maps the six raw exemplar draws to ranks (``llso.exemplar_ranks``, §L2
step 3) and moves levels NL..2 (step 4); TPCSO's ``pair_move`` pairs the permuted members of
each half (``tpcso.compete``: the first of a pair loses only on a strictly larger cost,
CSO_original.m) and moves each loser towards its winner and its half's attractor (§T3);
``half_means`` is its phase-1 attractor. Each replaces a dozen swarm-wide numpy calls and
their temporaries of ``llso.learn_reference`` / ``tpcso.learn_reference``. One module for
both: numba's cache is keyed on the file of the compiled function, so a kernel that calls
``learn_row`` from another file could keep a stale copy of it.

Bit-identical to the numpy code: the same float operations in the same order (numpy's
``w * R1 * v + R2 * (x1 - x) + phi * R3 * (x2 - x)`` is ``((w r1) v + r2 (x1 - x))
+ (phi r3)(x2 - x)``, no fused multiply-add), and numpy's clip ``np.minimum(np.maximum(x,
lo), hi)`` as numpy's SIMD loops compute it: a NaN operand propagates, a tie (+0 against -0)
returns the second operand (``np_clip``; ``np_maximum``/``np_minimum`` state the rules).
The random numbers are drawn by the caller, in numpy. Tested bit for bit against the numpy
references (tests/test_llso_kernel.py, tests/test_tpcso_kernel.py). ``price_absorb`` is both
algorithms' ``sweep`` (stored runs on terrain): the moved rows priced through the problem's
compiled cost and absorbed in one pass (tests/test_swarm_sweeps.py).
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.fermat_weber_kernel import stable_head
from uavbench.algorithms.numpy_float import (
    copy_row,
    exp_each,
    np_clip,
    stable_argsort,
    vector_sum,
)
from uavbench.algorithms.pso_kernel import first_least
from uavbench.algorithms.uniform import _fill_words, below, next_double, shuffle_kernel
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import cost_swarm


@njit(cache=True, inline="always")
def learn_row(X, V, i, E1, e1, E2, e2, R, j, w, phi, lower, upper, Vnext, k, Xn):
    """Particle i learns from E1[e1] and E2[e2] (docs/fidelity.md §L2, §T2): its new velocity
    into Vnext[k], its new position into Xn[j], with R[:, j] as r1, r2, r3.

    v <- (w r1) o v + r2 o (x_e1 - x) + (phi r3) o (x_e2 - x); x <- clip(x + v, lower, upper)
    """
    for d in range(X.shape[1]):
        x = X[i, d]
        v = (w * R[0, j, d]) * V[i, d] + R[1, j, d] * (E1[e1, d] - x)
        v = v + (phi * R[2, j, d]) * (E2[e2, d] - x)
        Vnext[k, d] = v
        Xn[j, d] = np_clip(x + v, lower[d], upper[d])


@njit(cache=True)
def exemplar_pair(j, size, nl, q1, q2, l1, l2, m1, m2):
    """``llso.exemplar_ranks`` for the j-th learner (rank size + j): its (k1, k2)."""
    level = min((size + j) // size, nl - 1) + 1
    if level == 2:  # two distinct members of L_1, the lower rank first
        b = q2[j] + (1 if q2[j] >= q1[j] else 0)
        return min(q1[j], b), max(q1[j], b)
    # two distinct better levels a < b, one of the LS members of each
    b = l2[j] + (1 if l2[j] >= l1[j] else 0)
    return min(l1[j], b) * size + m1[j], max(l1[j], b) * size + m2[j]


@njit(cache=True)
def level_move(X, V, order, size, nl, q1, q2, l1, l2, m1, m2, R, w, phi, lower, upper):
    """Levels NL..2 of one generation (docs/fidelity.md §L2-§L3): (members, Vnext, Xn), the
    learners, every particle's velocity after it (level 1 keeps its own) and the learners'
    new positions.

    ``order`` is the stable ascending order of the costs, LS = ``size``; q1..m2 are the raw
    draws of ``llso.exemplar_ranks`` and R the (3, N - LS, D) matrices r1, r2, r3.
    """
    n, dim = X.shape
    m = n - size
    members, Vnext, Xn = np.empty(m, dtype=np.int64), V.copy(), np.empty((m, dim))
    level_move_into(X, Vnext, order, size, nl, q1, q2, l1, l2, m1, m2, R, w, phi, lower,
                    upper, members, Xn)
    return members, Vnext, Xn


@njit(cache=True)
def level_move_into(X, V, order, size, nl, q1, q2, l1, l2, m1, m2, R, w, phi, lower, upper,
                    members, Xn):
    """``level_move`` into the caller's arrays: each learner's velocity in place in V (a
    learner reads only its own row of V, once, before writing it), the learners into
    members[:m] and their new positions into Xn[:m], m = N - LS."""
    for j in range(X.shape[0] - size):
        k1, k2 = exemplar_pair(j, size, nl, q1, q2, l1, l2, m1, m2)
        i = order[size + j]
        members[j] = i
        learn_row(X, V, i, X, order[k1], X, order[k2], R, j, w, phi, lower, upper, V, i, Xn)


@njit(cache=True)
def drawn_level_move(words, buffer, X, V, order, size, nl, high1, high2, w, phi, lower, upper):
    """``level_move`` with ``llso.learn``'s draws made here, in its order, on the
    generator's words (``uniform.stream``): q1, q2, l1, l2, m1, m2, then r1, r2, r3."""
    n, dim = X.shape
    m = n - size
    members, Vnext, Xn = np.empty(m, dtype=np.int64), V.copy(), np.empty((m, dim))
    drawn_level_move_into(words, buffer, X, Vnext, order, size, nl, high1, high2, w, phi,
                          lower, upper, np.empty((6, m), np.int64), np.empty(3 * m * dim),
                          members, Xn)
    return members, Vnext, Xn


@njit(cache=True)
def drawn_level_move_into(words, buffer, X, V, order, size, nl, high1, high2, w, phi, lower,
                          upper, draws, numbers, members, Xn):
    """``drawn_level_move`` into the caller's arrays (``level_move_into``'s), its draws into
    ``draws`` (6, >= m) and ``numbers`` (>= 3 m D): a run's loop allocates them once."""
    n, dim = X.shape
    m = n - size
    for j in range(m):
        draws[0, j] = below(words, buffer, size)
    for j in range(m):
        draws[1, j] = below(words, buffer, size - 1)
    for j in range(m):
        draws[2, j] = below(words, buffer, high1[j])
    for j in range(m):
        draws[3, j] = below(words, buffer, high2[j])
    for j in range(m):
        draws[4, j] = below(words, buffer, size)
    for j in range(m):
        draws[5, j] = below(words, buffer, size)
    R = numbers[:3 * m * dim]
    _fill_words(R, words)
    level_move_into(X, V, order, size, nl, draws[0], draws[1], draws[2], draws[3], draws[4],
                    draws[5], R.reshape((3, m, dim)), w, phi, lower, upper, members, Xn)


@njit(cache=True)
def _half(X, V, fitness, perm, k, A, R, start, w, phi, lower, upper, losers, Vnext, Xn,
          by_pair):
    """The pairs of half k (``tpcso.compete``), written from row ``start``; rows written.
    A loser's velocity goes to its own row of Vnext, or with ``by_pair`` to its pair's row
    (the row of Xn)."""
    m = perm.shape[0] // 2
    for p in range(m):
        first, second = perm[p], perm[m + p]
        first_loses = fitness[first] > fitness[second]
        winner, loser = (second, first) if first_loses else (first, second)
        j = start + p
        losers[j] = loser
        learn_row(X, V, loser, X, winner, A, k, R, j, w, phi, lower, upper, Vnext,
                  j if by_pair else loser, Xn)
    return m


@njit(cache=True)
def pair_move(X, V, fitness, perm0, perm1, A, R, w, phi, lower, upper):
    """Both halves' losers, half 1's pairs first: (losers, Vnext, Xn), the losers, every
    particle's velocity after the generation (winners keep their own) and the losers' new
    positions.

    ``perm0``/``perm1`` are the halves' permuted members, ``A`` the (2, D) attractors and R
    the (3, M, D) matrices r1, r2, r3 (M the number of pairs).
    """
    m = perm0.shape[0] // 2 + perm1.shape[0] // 2
    dim = X.shape[1]
    losers = np.empty(m, dtype=np.int64)
    Vnext, Xn = V.copy(), np.empty((m, dim))
    start = _half(X, V, fitness, perm0, 0, A, R, 0, w, phi, lower, upper, losers, Vnext, Xn,
                  False)
    _half(X, V, fitness, perm1, 1, A, R, start, w, phi, lower, upper, losers, Vnext, Xn, False)
    return losers, Vnext, Xn


@njit(cache=True)
def drawn_pair_move(words, buffer, X, V, fitness, first, second, A, w, phi, lower, upper):
    """``pair_move`` with ``tpcso.learn``'s draws made here, in its order, on the generator's
    words (``uniform.stream``): each half's permutation (numpy's shuffle of a copy), then
    r1, r2, r3."""
    perm0, perm1 = _drawn_pairs(words, buffer, first, second)
    R = np.empty((3, perm0.shape[0] // 2 + perm1.shape[0] // 2, X.shape[1]))
    _fill_words(R.reshape(-1), words)
    return pair_move(X, V, fitness, perm0, perm1, A, R, w, phi, lower, upper)


@njit(cache=True)
def _drawn_pairs(words, buffer, first, second):
    """Each half's permutation, numpy's shuffle of a copy (``tpcso.learn``'s first draws)."""
    perm0, perm1 = first.copy(), second.copy()
    shuffle_kernel(perm0, words, buffer)
    shuffle_kernel(perm1, words, buffer)
    return perm0, perm1


@njit(cache=True)
def drawn_pair_move_into(words, buffer, X, V, fitness, first, second, A, w, phi, lower,
                         upper, R, losers, Vm, Xn):
    """``drawn_pair_move`` into the caller's arrays, its r1, r2, r3 into R (3, M, D): the
    losers into ``losers``, their new positions into Xn and their new velocities into Vm,
    each in its pair's row (a run's loop allocates them once)."""
    perm0, perm1 = _drawn_pairs(words, buffer, first, second)
    _fill_words(R.reshape(-1), words)
    start = _half(X, V, fitness, perm0, 0, A, R, 0, w, phi, lower, upper, losers, Vm, Xn,
                  True)
    _half(X, V, fitness, perm1, 1, A, R, start, w, phi, lower, upper, losers, Vm, Xn, True)


@njit(cache=True)
def rows_mean(X, rows, out):
    """``X[rows].mean(axis=0)`` into ``out`` for D >= 2: numpy adds the rows in turn to a zero
    start and divides by the count (for D = 1 it sums pairwise, so ``tpcso`` keeps numpy
    there)."""
    for d in range(X.shape[1]):
        out[d] = 0.0
    for r in range(rows.shape[0]):
        for d in range(X.shape[1]):
            out[d] = out[d] + X[rows[r], d]
    for d in range(X.shape[1]):
        out[d] = out[d] / rows.shape[0]


@njit(cache=True)
def half_means(X, first, second):
    """(2, D): the mean of X's rows ``first`` and of its rows ``second`` (TPCSO phase 1, §T3),
    each ``rows_mean``."""
    A = np.empty((2, X.shape[1]))
    rows_mean(X, first, A[0])
    rows_mean(X, second, A[1])
    return A


@njit(cache=True)
def absorb(X, J, rows, Xr, Jr):
    """Copies of (X, J) with rows ``rows`` replaced by (Xr, Jr) (the tell's scatter)."""
    P, F = X.copy(), J.copy()
    absorb_into(P, F, rows, Xr, Jr)
    return P, F


@njit(cache=True)
def absorb_into(X, J, rows, Xr, Jr):
    """``absorb`` in place: rows ``rows`` of (X, J) replaced by (Xr, Jr)."""
    for j in range(rows.shape[0]):
        copy_row(X, rows[j], Xr, j)
        J[rows[j]] = Jr[j]


@njit(cache=True)
def price_absorb(X, J, rows, Xr, kernel):
    """The moved rows Xr priced by the problem's cost and absorbed: (P, F, costs, finite).

    ``kernel.cost_swarm`` (the costs ``evaluate`` computes), then ``absorb``; False (nothing
    priced) if Xr holds NaN or inf, as ``evaluate`` refuses it.
    """
    costs = np.empty(Xr.shape[0])
    if not cost_swarm(Xr, costs, *kernel):
        return X, J, costs, False
    P, F = absorb(X, J, rows, Xr, costs)
    return P, F, costs, True


@njit(cache=True)
def level_shift(records, pressure):
    """pressure * (r - max r), the exponent of ``llso.level_probabilities`` (docs/fidelity.md
    §L2, step 1)."""
    top = records.max()
    out = np.empty_like(records)
    for k in range(records.shape[0]):
        out[k] = pressure * (records[k] - top)
    return out


@njit(cache=True)
def roulette_pick(z, u):
    """``llso.roulette(z / z.sum(), rng)`` given u = 1 - r: the first k with c_k >= u c_K,
    c the running sum of the probabilities (``np.sum``: 0 + the pairwise sum; ``np.cumsum``
    and ``np.searchsorted`` on a non-decreasing c: in order)."""
    total = vector_sum(z)
    c = np.empty_like(z)
    run = 0.0
    for k in range(z.shape[0]):
        p = z[k] / total
        run = p if k == 0 else run + p
        c[k] = run
    target = u * c[-1]
    for k in range(z.shape[0]):
        if not c[k] < target:
            return k
    return z.shape[0] - 1


@njit(cache=True)
def phase_attractors_kernel(X, fitness, first, second, best_x, current, exemplar, top_q):
    """``tpcso.phase_attractors`` (docs/fidelity.md §T3) for D >= 2: (2, D). ``exemplar``:
    0 mean_of_bests, 1 other_best, 2 top_q_mean; each half's best by ``first_least`` (its
    first row of least cost), top_q_mean's q best by ``stable_head`` (the stable sort's)."""
    A = np.empty((2, X.shape[1]))
    if current == 1:  # the mean of each half
        rows_mean(X, first, A[0])
        rows_mean(X, second, A[1])
        return A
    if current == 3:  # the global best
        A[0, :] = best_x
        A[1, :] = best_x
        return A
    halves = (first, second)
    q = 1 if exemplar != 2 else top_q
    chosen = np.empty(2 * q, np.int64)
    for k in range(2):
        h = halves[k]
        f = np.empty(h.shape[0])
        for j in range(h.shape[0]):
            f[j] = fitness[h[j]]
        if q == 1:
            chosen[k] = h[first_least(f)]
        else:
            head = stable_head(f, q)
            for j in range(head.shape[0]):
                chosen[k * q + j] = h[head[j]]
    if exemplar == 1:  # the other half's best
        A[0, :] = X[chosen[1]]
        A[1, :] = X[chosen[0]]
        return A
    rows_mean(X, chosen, A[0])  # the mean of the halves' bests (q of each)
    A[1, :] = A[0]
    return A


@njit(cache=True)
def pair_terrain_run(X, V, fitness, first, second, best_x, best_f, w, params, lower, upper,
                     kernel, words, buffer, completed, iterations):
    """``iterations`` TPCSO generations in one loop, each ``tpcso.sweep``'s: a new split
    (``resplit``: numpy's permutation of 0..N-1, its halves sorted), the phase's attractors
    (``phase_attractors_kernel``), ``drawn_pair_move_into``, ``price_absorb``'s
    pricing and absorption, the best so far (strict "<") and the inertia damping, on the
    loop's own copies of X, V and fitness, moved in place.

    ``params`` = (damping, harmonised, phi, horizon T_m, tau1, tau2, exemplar, top_q,
    resplit); ``completed`` the generations done before. Returns (X, V, fitness, first,
    second, best_x, best_f, w, done, finite, costs (done, M), bests (done,)); ``finite``
    False when a loser's move was not finite (that generation not returned: the caller
    refuses it, as ``evaluate`` does).
    """
    damping, harmonised, phi, horizon, tau1, tau2, exemplar, top_q, resplit = params
    n, dim = X.shape
    m = first.shape[0] // 2 + second.shape[0] // 2
    if resplit:
        m = (n // 2) // 2 + (n - n // 2) // 2
    costs, bests = np.empty((iterations, m)), np.empty(iterations)
    # the loop's own copies, moved in place: the losers' velocities go to rows of their own
    # (Vm, written apart from V they keep the vector loop, ``learn_row``), then to V once all
    # moved; positions change only when the priced losers are absorbed. Work arrays once.
    X, V, fitness = X.copy(), V.copy(), fitness.copy()
    losers, Xn, Vm = np.empty(m, np.int64), np.empty((m, dim)), np.empty((m, dim))
    R = np.empty((3, m, dim))
    for t in range(iterations):
        if resplit:  # a random even split, each half ascending (``tpcso.random_halves``)
            perm = np.arange(n)
            shuffle_kernel(perm, words, buffer)
            first, second = np.sort(perm[: n // 2]), np.sort(perm[n // 2:])
        # the phase of this generation, by progress t / T_m
        tau = (completed + t) / horizon
        current = 1 if tau < tau1 else (2 if tau < tau2 else 3)
        A = phase_attractors_kernel(X, fitness, first, second, best_x, current, exemplar,
                                    top_q)
        # pair, compete and move the losers
        drawn_pair_move_into(words, buffer, X, V, fitness, first, second, A,
                             w if harmonised else 1.0, phi, lower, upper, R, losers, Vm, Xn)
        # price and absorb them (``price_absorb``), their velocities too
        f = costs[t]
        if not cost_swarm(Xn, f, *kernel):
            return X, V, fitness, first, second, best_x, best_f, w, t, False, costs[:t], \
                bests[:t]
        absorb_into(X, fitness, losers, Xn, f)
        for j in range(m):
            copy_row(V, losers[j], Vm, j)
        # the best so far (strict "<"): only the losers moved
        k = first_least(f)
        if f[k] < best_f:
            best_f = f[k]
            best_x = Xn[k].copy()
        bests[t] = best_f
        w = w * damping
    return X, V, fitness, first, second, best_x, best_f, w, iterations, True, costs, bests


@njit(cache=True)
def relative_improvement(previous, current):
    """``llso.relative_improvement``: r_k = |F_prev - f*| / |F_prev| (docs/fidelity.md §L6)."""
    if not np.isfinite(previous):
        return 1.0 if np.isfinite(current) else 0.0
    if abs(previous) < 1e-100:
        return 1.0
    return abs(previous - current) / abs(previous)


@njit(cache=True)
def level_terrain_run(X, V, fitness, records, best_x, best_f, w, params, pool, lower, upper,
                      kernel, words, buffer, iterations, evaluations):
    """LL-PSO generations in one loop, each ``llso.sweep``'s: NL by roulette on
    exp(pressure r_k) (the C library's exp, ``exp_each``, as ``choose_level``; the
    draw 1 - U as ``choose_level``'s), the stable order of the costs, ``drawn_level_move``,
    ``price_absorb``, the best so far (strict "<"), r_k and the inertia damping. It moves its
    own copies of X, V and fitness in place (``drawn_level_move_into``, ``absorb_into``) and
    prices the learners into ``costs``, with its work arrays allocated once.

    Runs ``iterations`` generations, or fewer when ``evaluations`` (>= 0) rows are priced
    first (the generation that reaches them ends the loop). ``params`` = (pressure, phi,
    damping, harmonised); ``records`` is updated in place. Returns (X, V, fitness, records,
    best_x, best_f, w, nl, done, finite, costs (all rows, in order), rows (done,), bests
    (done,)), ``nl`` the last NL; ``finite`` False when a learner's move was not finite
    (the caller refuses the run; the velocities returned then hold that generation's moves).
    """
    pressure, phi, damping, harmonised = params
    n, dim = X.shape
    costs, rows, bests = np.empty(iterations * n), np.empty(iterations, np.int64), \
        np.empty(iterations)
    # the loop's own copies, moved in place; its work arrays, allocated once (the most
    # learners: the largest NL of the pool)
    X, V, fitness = X.copy(), V.copy(), fitness.copy()
    most = n - n // pool.max()
    draws, numbers = np.empty((6, most), np.int64), np.empty(3 * most * dim)
    members_all, Xn_all = np.empty(most, np.int64), np.empty((most, dim))
    high1, high2 = np.empty(most, np.int64), np.empty(most, np.int64)
    priced, nl = 0, 0
    for t in range(iterations):
        # NL by roulette (docs/fidelity.md §L2, step 1)
        shift = level_shift(records, pressure)
        z = exp_each(shift)
        k = roulette_pick(z, 1.0 - next_double(words))
        nl = pool[k]
        # the levels: the stable ascending order, LS ranks each (step 2)
        order = stable_argsort(fitness)
        size = n // nl
        m = n - size
        for j in range(m):  # ``llso.level_highs``
            level = min((size + j) // size, nl - 1) + 1
            high1[j], high2[j] = max(level - 1, 1), max(level - 2, 1)
        # levels NL..2 learn (steps 3-4, their velocities in place); priced and absorbed
        members, Xn = members_all[:m], Xn_all[:m]
        drawn_level_move_into(words, buffer, X, V, order, size, nl, high1, high2,
                              w if harmonised else 1.0, phi, lower, upper, draws, numbers,
                              members, Xn)
        f = costs[priced:priced + m]
        if not cost_swarm(Xn, f, *kernel):
            return X, V, fitness, records, best_x, best_f, w, nl, t, False, costs[:priced], \
                rows[:t], bests[:t]
        absorb_into(X, fitness, members, Xn, f)
        # the best so far (strict "<"; §L7), then r_k of the chosen k (step 5, §L6)
        previous = best_f
        first = first_least(f)
        if f[first] < previous:
            best_f = f[first]
            best_x = Xn[first].copy()
        records[k] = relative_improvement(previous, best_f)
        priced += m
        rows[t], bests[t] = m, best_f
        w = w * damping
        if 0 <= evaluations <= priced:
            return X, V, fitness, records, best_x, best_f, w, nl, t + 1, True, \
                costs[:priced], rows[:t + 1], bests[:t + 1]
    return X, V, fitness, records, best_x, best_f, w, nl, iterations, True, costs[:priced], \
        rows, bests
