"""Compiled generation steps of L-SHADE and jSO (``algorithms/shade.py``), one pass each.

Each is tested bit for bit against the readable numpy reference it replaces
(``shade.sample_cr_reference``, ``shade.sample_f_reference``, ``shade.trials_reference``,
``shade.tell_generation_reference``, ``np.sum``; ``tests/test_shade_kernel.py``): the same float
operations in the same order, and the random numbers drawn by the caller with numpy.
Sums are numpy's (``numpy_float.pairwise_sum``); the first rows of a stable order
are selected, not sorted (``smallest``).
"""

from __future__ import annotations

import math

import numpy as np

from uavbench.algorithms.normal import cauchy, ziggurat
from uavbench.algorithms.numpy_float import np_maximum, np_minimum, pairwise_sum
from uavbench.algorithms.pso_kernel import first_least
from uavbench.algorithms.uniform import _fill_words, below, next_double
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import cost_swarm

# ---- ask: the parameters F_i, CR_i (SHADE) ----------------------------------------------------


@njit(cache=True, inline="always")
def _cross_rate(v, terminal):
    """CR_i from its normal draw v: clipped to [0, 1] as np.clip (NaN and -0.0 kept), 0 where
    the memory entry is terminal (L-SHADE)."""
    v = 0.0 if v < 0.0 else v
    v = 1.0 if v > 1.0 else v
    return 0.0 if terminal else v


@njit(cache=True, inline="always")
def _scale(v):
    """F_i from M_F,r + spread draw v (SHADE randc): truncated to 1 as np.minimum (NaN kept);
    the caller draws again where v <= 0."""
    return 1.0 if v > 1.0 else v


@njit(cache=True)
def cross_rates(draws, terminal):
    """``shade.sample_cr_reference`` after its normal draws (``_cross_rate``)."""
    CR = np.empty(draws.shape[0])
    for i in range(draws.shape[0]):
        CR[i] = _cross_rate(draws[i], terminal[i])
    return CR


@njit(cache=True)
def place_scales(F, mean, rows, draws, spread):
    """F_i = M_F,r + spread draw at ``rows`` (``_scale``); returns the rows where F_i <= 0,
    to redraw."""
    redo = np.empty(rows.shape[0], dtype=np.int64)
    m = 0
    for j in range(rows.shape[0]):
        i = rows[j]
        v = mean[i] + spread * draws[j]
        F[i] = _scale(v)
        if v <= 0.0:
            redo[m] = i
            m += 1
    return redo[:m]


@njit(cache=True)
def scales(mean, draws, spread):
    """``place_scales`` on every row of a new F: (F, the rows to redraw)."""
    F = np.empty(mean.shape[0])
    return F, place_scales(F, mean, np.arange(mean.shape[0]), draws, spread)


@njit(cache=True)
def sample_kernel(words, buffer, memory_f, memory_cr, terminal, n, f_spread, cr_spread):
    """``shade.sample_parameters_reference`` with its draws made here, in numpy's order, on
    the generator's words (``uniform.stream``): r_i (integers), CR_i (normal about M_CR,r),
    F_i (Cauchy about M_F,r, the non-positive ones redrawn together, in row order): (F, CR).

    Each value is formed as it is drawn (``_cross_rate``, ``_scale``; one draw per row in
    row order, as the batches of the reference draw them), so only r, F, CR and the rows to
    redraw are allocated."""
    slots = np.empty(n, dtype=np.int64)
    for i in range(n):
        slots[i] = below(words, buffer, memory_f.shape[0])
    CR = np.empty(n)
    for i in range(n):  # rng.normal(M_CR[r], spread): loc + spread z
        CR[i] = _cross_rate(memory_cr[slots[i]] + cr_spread * ziggurat(words),
                            terminal[slots[i]])
    # F_i = M_F,r + spread Cauchy, truncated to 1; the rows where F_i <= 0 drawn again
    F, redo = np.empty(n), np.empty(n, dtype=np.int64)
    m = 0
    for i in range(n):
        v = memory_f[slots[i]] + f_spread * cauchy(words)
        F[i] = _scale(v)
        redo[m] = i
        m += v <= 0.0
    while m:
        left = 0
        for j in range(m):  # one draw per row left, in row order (compacted in place)
            i = redo[j]
            v = memory_f[slots[i]] + f_spread * cauchy(words)
            F[i] = _scale(v)
            redo[left] = i
            left += v <= 0.0
        m = left
    return F, CR


# ---- ask: current-to-pbest/1 with the archive, midpoint repair, binomial crossover -----------


@njit(cache=True)
def drawn_generation(words, buffer, X, archive, order, count, F, Fw, CR, lower, upper):
    """``shade.trials`` and the archive's deletion keys with their draws made here, in
    numpy's order, on the generator's words: the pbest picks U[0,1) (N,), the donors' raw
    draws (N,) twice, the crossover's U[0,1) (N, D) and j_rand (N,), then the keys
    U[0,1) (|A| + N,). Returns (U, keys)."""
    n, dim = X.shape
    picks = np.empty(n)
    for i in range(n):
        picks[i] = next_double(words)
    draw1, draw2, jrand = np.empty(n, np.int64), np.empty(n, np.int64), np.empty(n, np.int64)
    for i in range(n):
        draw1[i] = below(words, buffer, n - 1)
    for i in range(n):
        draw2[i] = below(words, buffer, n + archive.shape[0] - 2)
    rand = np.empty((n, dim))
    _fill_words(rand.reshape(-1), words)
    for i in range(n):
        jrand[i] = below(words, buffer, dim)
    U = trial_kernel(X, archive, order, picks, count, draw1, draw2, F, Fw, CR, rand, jrand,
                     lower, upper)
    keys = np.empty(archive.shape[0] + n)
    _fill_words(keys, words)
    return U, keys


@njit(cache=True)
def _donors(i, draw1, draw2):
    """SHADE donors: r1 from P \\ {i}, r2 from P u A \\ {i, r1}, each draw shifted past the
    taken indices in ascending order (``shade.shift_past``)."""
    r1 = draw1 + (draw1 >= i)
    lo, hi = (i, r1) if i < r1 else (r1, i)
    r2 = draw2 + (draw2 >= lo)
    return r1, r2 + (r2 >= hi)


@njit(cache=True)
def trial_kernel(X, archive, order, picks, count, draw1, draw2, F, Fw, CR, rand, jrand, lower,
                 upper):
    """One generation's trial vectors U (N, D) (``shade.trials_reference``).

    ``order``: the stable order of the costs (its first ``count`` at least); ``picks`` (N,)
    U[0,1) and ``count`` the pbest draw; ``draw1``, ``draw2`` (N,) the donors' raw draws;
    ``rand`` (N, D) and ``jrand`` (N,) the binomial crossover's draws.
    """
    n, dim = X.shape
    U = np.empty((n, dim))
    for i in range(n):
        p = order[int(picks[i] * count)]                 # x_pbest among the count best
        r1, r2 = _donors(i, draw1[i], draw2[i])
        pool, row = (X, r2) if r2 < n else (archive, r2 - n)
        fw, f, cr, jr = Fw[i], F[i], CR[i], jrand[i]
        for d in range(dim):  # as selects, no branch: the row's loop vectorises better
            x = X[i, d]
            # current-to-pbest/1: x + F_w (x_pbest - x) + F (x_r1 - x_r2) (SHADE; jSO F_w)
            v = x + fw * (X[p, d] - x) + f * (X[r1, d] - pool[row, d])
            # midpoint repair: halfway from x to the violated bound (SHADE), in that order
            lo, hi = lower[d], upper[d]
            v = (lo + x) / 2.0 if v < lo else v
            v = (hi + x) / 2.0 if v > hi else v
            # binomial crossover: v where rand <= CR_i or at j_rand, else x (SHADE)
            U[i, d] = v if (rand[i, d] <= cr) | (d == jr) else x
    return U


# ---- tell: selection, archive, memory (Lehmer means), LPSR, archive trimming -----------------


@njit(cache=True)
def _improved(old, new):
    """Whether a success went from +inf to a finite cost (``shade.improvement_weights``)."""
    return np.isinf(old) and np.isfinite(new)


@njit(cache=True)
def _weights(fitness, f_new, beaten, w):
    """``shade.improvement_weights`` of the rows ``beaten`` into w[:len(beaten)], without
    gathering them: |df| / sum |df|, or 1/k on the k infinite ones (numpy's bool / k)."""
    m = beaten.shape[0]
    k = 0
    for j in range(m):
        k += _improved(fitness[beaten[j]], f_new[beaten[j]])
    if k > 0:
        for j in range(m):
            w[j] = (1.0 if _improved(fitness[beaten[j]], f_new[beaten[j]]) else 0.0) / k
        return
    for j in range(m):
        w[j] = abs(fitness[beaten[j]] - f_new[beaten[j]])
    total = 0.0 + pairwise_sum(w, 0, m)  # np.sum: its identity, then the pairwise sum
    for j in range(m):
        w[j] = w[j] / total


@njit(cache=True)
def _weighted_sum(w, values, rows, square, scratch):
    """sum w S (or sum w S^2) of S = values[rows], numpy's elementwise products and pairwise
    sum, with ``scratch`` for the products."""
    m = rows.shape[0]
    for j in range(m):
        v = values[rows[j]]
        scratch[j] = w[j] * (v * v) if square else w[j] * v
    return 0.0 + pairwise_sum(scratch, 0, m)


@njit(cache=True)
def _update_memory(M_F, M_CR, terminal, k, F, CR, beaten, w, averaged):
    """``shade.update_memory`` on copies, S_F = F[beaten], S_CR = CR[beaten] with the
    weights w; entry k written (the slot's advance is the caller's)."""
    M_F, M_CR, terminal = M_F.copy(), M_CR.copy(), terminal.copy()
    scratch = np.empty(beaten.shape[0])
    # mean_WL = sum w S^2 / sum w S (L-SHADE)
    new_f = _weighted_sum(w, F, beaten, True, scratch) / _weighted_sum(w, F, beaten, False,
                                                                        scratch)
    M_F[k] = (new_f + M_F[k]) / 2.0 if averaged else new_f
    cross = _weighted_sum(w, CR, beaten, False, scratch)
    top = CR[beaten[0]]  # S_CR.max(): NaN if any is
    for j in range(1, beaten.shape[0]):
        v = CR[beaten[j]]
        top = v if v != v or v > top else top
    if terminal[k] or top == 0.0 or cross == 0.0:
        terminal[k] = True
    else:
        new_cr = _weighted_sum(w, CR, beaten, True, scratch) / cross
        M_CR[k] = (new_cr + M_CR[k]) / 2.0 if averaged else new_cr
    return M_F, M_CR, terminal


@njit(cache=True)
def smallest(values, count):
    """np.sort(stable_order(values)[:count]): the indices of the ``count`` smallest values,
    ties to the earlier, ascending. The stable order's first ``count`` are the values below
    the count-th smallest v and the first of those equal to v (no NaN: the costs have none,
    the keys are U[0,1)); one selection and one pass instead of a sort."""
    if count <= 0:  # archive rate 0: none kept
        return np.empty(0, dtype=np.int64)
    v = np.partition(values, count - 1)[count - 1]
    ties = count - (values < v).sum()  # how many of the values equal to v are kept
    keep, m = np.empty(count, dtype=np.int64), 0
    for i in range(values.shape[0]):
        if values[i] < v or (values[i] == v and ties > 0):
            ties -= values[i] == v
            keep[m] = i
            m += 1
    return keep


SELECT_FROM = 200  # rows from which the pbest head is selected, not sorted (head_in_order)


@njit(cache=True)
def head_in_order(values, count):
    """``np.argsort(values, kind="stable")[:count]``: the stable order's first ``count``
    (the pbest candidates; no NaN, the runner refuses it). From ``SELECT_FROM`` rows the
    ``count`` are selected first (``smallest``) and only they are sorted: 466 costs and a
    head of 117 take 6.1 against 9.2 us, 300 and 60 3.6 against 5.4 us, but 100 and 15 1.65
    against 1.44 us (the 2-core VM); below, numba's merge sort of all. The order is unique,
    so either way gives the same indices."""
    if values.shape[0] < SELECT_FROM:
        return np.argsort(values, kind="mergesort")[:count]
    keep = smallest(values, count)  # ascending indices: the sort below keeps ties in order
    return keep[np.argsort(values[keep], kind="mergesort")]


@njit(cache=True)
def _heads(values, count):
    """``smallest`` when it keeps fewer than all, else every index (nothing deleted)."""
    if count < values.shape[0]:
        return smallest(values, count)
    return np.arange(values.shape[0])


@njit(cache=True)
def tell_kernel(X, fitness, U, f_new, archive, F, CR, keys, M_F, M_CR, terminal, k, averaged,
                n_next, archive_rate):
    """``shade.tell_generation_reference`` after the first generation, but the best and
    the slot's advance: (X, J, archive, M_F, M_CR, terminal, success count).

    ``n_next``: N_{G+1} from the LPSR schedule (at least N_min). Each kept row is copied
    once, straight to its place in the next population or archive.
    """
    n, dim = X.shape
    # selection: u replaces x if f(u) <= f(x); a strict improvement is a success, and the
    # parents beaten strictly join the archive (one pass: np.where and np.flatnonzero's)
    J, replaced, beaten = np.empty(n), np.empty(n, np.bool_), np.empty(n, np.int64)
    wins = 0
    for i in range(n):
        replaced[i] = f_new[i] <= fitness[i]
        J[i] = f_new[i] if replaced[i] else fitness[i]
        beaten[wins] = i
        wins += f_new[i] < fitness[i]
    beaten = beaten[:wins]
    if beaten.size:  # S_F, S_CR and their weights (SHADE), then entry k (L-SHADE; jSO averaged)
        w = np.empty(beaten.shape[0])
        _weights(fitness, f_new, beaten, w)
        M_F, M_CR, terminal = _update_memory(M_F, M_CR, terminal, k, F, CR, beaten, w,
                                             averaged)
    # LPSR: keep the N_{G+1} best in their order
    rows = _heads(J, n_next)
    P = np.empty((rows.shape[0], dim))
    for j in range(rows.shape[0]):
        source, i = (U, rows[j]) if replaced[rows[j]] else (X, rows[j])
        for d in range(dim):
            P[j, d] = source[i, d]
    # |A| <= round(r_arc N_{G+1}): random deletion, the smallest keys in order (SHADE)
    size = archive.shape[0]
    kept = _heads(keys[:size + beaten.shape[0]], int(math.floor(archive_rate * P.shape[0] + 0.5)))
    A = np.empty((kept.shape[0], dim))
    for j in range(kept.shape[0]):
        source, i = (archive, kept[j]) if kept[j] < size else (X, beaten[kept[j] - size])
        for d in range(dim):
            A[j, d] = source[i, d]
    return P, J[rows], A, M_F, M_CR, terminal, beaten.shape[0]


@njit(cache=True)
def _spent(evaluations, iteration, max_evaluations, iterations):
    """``shade.progress``: nfe / max_nfe or g / G (the larger; 0: no such horizon), at most 1."""
    spent = -np.inf
    if max_evaluations:
        spent = evaluations / max_evaluations
    if iterations:
        spent = max(spent, iteration / iterations)
    return min(1.0, spent)


@njit(cache=True)
def shade_terrain_run(X, fitness, archive, M_F, M_CR, terminal, slot, evaluations, iteration,
                      best_x, best_f, lower, upper, settings, kernel, words, buffer,
                      generations, budget):
    """L-SHADE's or jSO's generations in one loop, each ``ask`` then ``tell_generation``:
    F_i, CR_i (``sample_kernel``; jSO: the stage clamps, F_w and p by the schedules,
    ``jso.clamp_by_stage``, ``weighted_scale``, ``p_schedule``), the trials and the keys
    (``drawn_generation``), their costs (``kernel.cost_swarm``), then ``tell_kernel`` with
    the LPSR size, the slot's advance and the best so far (strict "<").

    ``settings`` = (n_min, archive rate, averaged, memory cycle, max_evaluations and
    iterations (0: none), jSO, p (L-SHADE's), p_max, p_min, p decreasing, the stage tables
    (CR floors, F cap, F_w stages, late F_w), the Cauchy and normal spreads). Runs
    ``generations`` generations, or fewer when ``budget`` (>= 0) rows are priced first.
    Returns (X, fitness, archive, M_F, M_CR, terminal, slot, evaluations, best_x, best_f,
    done, finite, costs (all rows), rows (done,), bests (done,)); ``finite`` False when a
    trial held a non-finite value (that generation not returned: the caller refuses it).
    """
    (n_init, n_min, archive_rate, averaged, cycle, max_evaluations, horizon, jso, p_best,
     p_max, p_min, decreasing, cr_floors, f_cap, fw_stages, fw_late, f_spread,
     cr_spread) = settings
    # every row priced, in order: the loop stops within one generation past a budget
    size = generations * X.shape[0]
    costs = np.empty(size if budget < 0 else min(size, budget + X.shape[0]))
    rows, bests = np.empty(generations, np.int64), np.empty(generations)
    priced = 0
    for t in range(generations):
        n = X.shape[0]
        spent = _spent(evaluations, iteration, max_evaluations, horizon)
        # F_i and CR_i from a random memory entry each (SHADE)
        F, CR = sample_kernel(words, buffer, M_F, M_CR, terminal, n, f_spread, cr_spread)
        Fw, p = F, p_best
        if jso:  # the stage clamps, F_w and p by the fraction of the run spent
            for s in range(cr_floors.shape[0]):
                if spent < cr_floors[s, 0]:
                    for i in range(n):
                        CR[i] = np_maximum(CR[i], cr_floors[s, 1])
                    break
            if spent < f_cap[0]:
                for i in range(n):
                    F[i] = np_minimum(F[i], f_cap[1])
            factor = fw_late
            for s in range(fw_stages.shape[0]):
                if spent < fw_stages[s, 0]:
                    factor = fw_stages[s, 1]
                    break
            Fw = factor * F
            p = p_max - (p_max - p_min) * spent if decreasing else \
                p_min + (p_max - p_min) * spent
        # current-to-pbest/1/bin with the archive; the archive's deletion keys
        count = min(max(2, int(math.floor(n * p + 0.5))), n)
        order = head_in_order(fitness, count)  # the stable order's first count
        U, keys = drawn_generation(words, buffer, X, archive, order, count, F, Fw, CR, lower,
                                   upper)
        f = np.empty(n)
        if not cost_swarm(U, f, *kernel):
            return X, fitness, archive, M_F, M_CR, terminal, slot, evaluations, best_x, \
                best_f, t, False, costs[:priced], rows[:t], bests[:t]
        # selection, archive, memory and LPSR (tell_generation)
        evaluations, iteration = evaluations + n, iteration + 1
        n_next = max(n_min, int(math.floor(
            n_init + (n_min - n_init) * _spent(evaluations, iteration, max_evaluations,
                                               horizon) + 0.5)))
        X, fitness, archive, M_F, M_CR, terminal, successes = tell_kernel(
            X, fitness, U, f, archive, F, CR, keys, M_F, M_CR, terminal, slot, averaged,
            n_next, archive_rate)
        if successes:
            slot = (slot + 1) % cycle
        first = first_least(f)  # the best so far: strict improvement, first of ties
        if f[first] < best_f:
            best_f = f[first]
            best_x = U[first].copy()
        costs[priced:priced + n] = f
        priced += n
        rows[t], bests[t] = n, best_f
        if 0 <= budget <= priced:
            return X, fitness, archive, M_F, M_CR, terminal, slot, evaluations, best_x, \
                best_f, t + 1, True, costs[:priced], rows[:t + 1], bests[:t + 1]
    return X, fitness, archive, M_F, M_CR, terminal, slot, evaluations, best_x, best_f, \
        generations, True, costs[:priced], rows, bests
