"""FWL-PSO's, LL-PSO's and TPCSO's iterations on the terrain problem, compiled with its cost
(``fused.FUSED``).

The numbers of each algorithm's ask/tell, iteration by iteration, a run's chunk in one
call, every row priced by the terrain problem's compiled cost
(``problems.terrain.kernel.price_blocks``, what ``evaluate`` runs):

- FWL-PSO (``algorithms/fwlpso.py``): PSO's synchronous move (eqs. 15-18,
  ``terrain.move_particle``) towards the Fermat-Weber point, the personal bests (eq. 19),
  X_G (eqs. 11a, 12), the damping, then the next attractor from the elites
  (``swarm_kernel.fermat_weber_point``, eqs. 11, 13-14);
- LL-PSO (``algorithms/llso.py``): each generation's level number by the roulette
  (``swarm_kernel.level_weights``: the C library's exp, as ``llso.level_probabilities``),
  the stable order, the learners' draws and moves (``swarm_kernel.exemplar_draws``,
  ``learner_row``), their costs, the best so far, the chosen level's record;
- TPCSO (``algorithms/tpcso.py``): each generation's halves (resplit) and pairs by numpy's
  permutations (``swarm_kernel.shuffle``), the attractors (``swarm_kernel.phase_targets``),
  the losers' draws and moves, their costs, the best so far.

The learners move, are priced and absorbed a block of rows at a time (the cost kernel's
``BLOCK``), which keeps the rows in cache; the blocks' order cannot change a number (see
``_level_generation``, ``_pair_generation``). The draws are numba's ``Generator`` calls in
the algorithms' order (numpy's stream; the self-check of ``uavbench.numerics`` guards them,
and ``swarm_kernel``'s own self-checks the permutations, the roulette and the row means:
where one fails, its loop declines and the generic loop runs). These loops link this file,
``fused/terrain.py``, the cost kernel, ``algorithms/swarm_kernel.py`` and
``numerics/pairwise.py``; numba's cache is used while it is known to be compiled against all
five (``terrain.cache_is_fresh``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from uavbench.algorithms import swarm_kernel
from uavbench.algorithms.base import evolve
from uavbench.algorithms.swarm_kernel import (
    OTHER_BEST,
    TOP_Q,
    compete_pairs,
    exemplar_draws,
    fermat_weber_point,
    learner_row,
    level_weights,
    phase_targets,
    relative_improvement,
    roulette_index,
    shuffle,
)
from uavbench.fused import Iterations, iterations_left
from uavbench.fused.terrain import LINKED, cache_is_fresh, pso_step
from uavbench.numerics import pairwise
from uavbench.problems.terrain.kernel import BLOCK, block_scratch, price_blocks

HERE = Path(__file__).resolve()
SOURCES = (HERE, *LINKED, Path(swarm_kernel.__file__).resolve(),
           Path(pairwise.__file__).resolve())
CACHE = cache_is_fresh(HERE.parent / "__pycache__" / f"{HERE.stem}.sources.sha256", HERE,
                       SOURCES)
CHUNK = 256  # generations a call at most where the runner sets no iteration limit


# ---- FWL-PSO -------------------------------------------------------------------------------


@njit(cache=CACHE)
def _fwl_run(X, V, Xp, Jp, attractor, best_x, w, damping, c1, c2, vmax, lower, upper, mirror,
             rng, iterations, kernel, elite_count, finite_pool, from_previous,
             weiszfeld_iterations, tol):
    """``iterations`` FWL-PSO iterations in place: (done, finite, w, costs, bests);
    ``attractor`` is the Fermat-Weber point F, ``best_x`` X_G."""
    n, dim = X.shape
    scratch = block_scratch(dim)
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    for t in range(iterations):
        # move towards F, price, personal bests (eqs. 15-19), as PSO's
        if not pso_step(X, V, Xp, Jp, attractor, w, c1, c2, vmax, lower, upper, mirror, rng,
                        costs[t], scratch, kernel):
            return t, False, w, costs[:t], bests[:t]
        # X_G, eqs. (11a), (12): the first row of least cost
        first = np.argmin(Jp)
        bests[t] = Jp[first]
        best_x[:] = Xp[first, :]
        # inertia damping once per iteration
        w = w * damping
        # the next attractor: the elites' Fermat-Weber point, eqs. (11), (13)-(14)
        attractor[:] = fermat_weber_point(Xp, Jp, elite_count, finite_pool, attractor,
                                          from_previous, weiszfeld_iterations, tol)
    return iterations, True, w, costs, bests


def fwlpso_iterations(params, state, rng: np.random.Generator, problem,
                      iterations: int | None, evaluations: int | None) -> Iterations | None:
    """The fused loop of FWL-PSO on a terrain problem: whole iterations of N rows. None
    before the first ``tell``, with the numpy cost backend, or where the compiled
    Weiszfeld step is not numpy's here (``swarm_kernel.weiszfeld_agrees``)."""
    from uavbench.algorithms.fermat_weber import weiszfeld_numpy
    from uavbench.algorithms.fwlpso import _tolerance

    n = state.X.shape[0]
    count = iterations_left(iterations, evaluations, n)
    if not state.initialised or state.cursor != 0 or count < 1 or \
            problem.row_kernel() is None or not swarm_kernel.weiszfeld_agrees(weiszfeld_numpy):
        return None
    kernel = problem.row_kernel()[1]
    X, V, Xp, Jp = (np.array(a, dtype=np.float64, order="C") for a in
                    (state.X, state.V, state.Xp, state.Jp))
    attractor, best_x = (np.array(a, dtype=np.float64) for a in (state.attractor, state.best_x))
    done, finite, w, costs, bests = _fwl_run(
        X, V, Xp, Jp, attractor, best_x, float(state.w), float(params.inertia_damping),
        float(params.cognitive), float(params.social), np.ascontiguousarray(state.vmax),
        np.ascontiguousarray(state.lower), np.ascontiguousarray(state.upper),
        params.boundary == "mirror", rng, count, kernel, int(params.elite_count),
        params.elite_pool == "finite", params.weiszfeld_start == "previous",
        int(params.weiszfeld_iterations), float(_tolerance(state)))
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp, best_x=best_x, best_f=float(bests[-1]),
                   attractor=attractor, w=w, iteration=state.iteration + done, pending_V=None)
    return state, costs.reshape(-1), np.full(done, n, dtype=np.int64), bests


# ---- LL-PSO and TPCSO: whole generations, a run's chunk in one call ------------------------


@njit(cache=CACHE)
def _first_least(costs):
    """np.argmin's first least cost (the tells' ``first_best``)."""
    first = 0
    for r in range(1, costs.shape[0]):
        if costs[r] < costs[first]:
            first = r
    return first


@njit(cache=CACHE)
def _level_generation(X, V, J, nl, w, phi, lower, upper, rng, buf, costs, best_x, best_f,
                      kernel):
    """One LL-PSO generation in place after the roulette: (rows priced, best_f, finite).

    The learners move a block of ``BLOCK`` ranks at a time from the worst up, each block
    priced and absorbed into X and J at once: a learner reads only its own row and rows of
    better levels, which move later, so every learner reads the start-of-generation
    positions (``llso.learn``'s block) and X ends as ``llso.tell``'s scatter leaves it."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    order = np.argsort(J, kind="mergesort")  # stable ascending, eq. (11a)'s order
    size = n // nl
    m = n - size
    k1, k2 = exemplar_draws(m, size, nl, rng)
    R = rng.random((3, m, dim))
    x, y, z, out, work = block_scratch(dim)
    top = m
    while top > 0:  # the block of learners lo..top-1
        lo = max(0, top - BLOCK)
        finite = True
        for r in range(lo, top):
            finite = learner_row(X, V, order[size + r], order[k1[r]], X[order[k2[r]]], R, r,
                                 w, phi, lower, upper, buf[r - lo]) and finite
        if not finite:
            return m, best_f, False
        price_blocks(buf[:top - lo], costs[lo:top], x, y, z, out, work, spherical, start, end,
                     ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax,
                     cp)
        for r in range(lo, top):
            X[order[size + r], :] = buf[r - lo, :]
            J[order[size + r]] = costs[r]
        top = lo
    # the best so far: the first least new cost, if strictly below (docs/fidelity.md §L7)
    first = _first_least(costs[:m])
    if costs[first] < best_f:
        best_f = costs[first]
        best_x[:] = X[order[size + first], :]
    return m, best_f, True


@njit(cache=CACHE)
def _llso_run(X, V, J, best_x, best_f, records, pool, pressure, harmonised, w, damping, phi,
              lower, upper, rng, iterations, evaluations, kernel):
    """Up to ``iterations`` LL-PSO generations in place, stopping after the one that
    reaches ``evaluations`` rows (< 0: no limit): (done, finite, best_f, w, the last level
    number, costs, rows, bests)."""
    n, dim = X.shape
    buf = np.empty((BLOCK, dim))
    costs, rows, bests = np.empty(iterations * n), np.empty(iterations, np.int64), \
        np.empty(iterations)
    priced, t, nl = 0, 0, -1
    while t < iterations and (evaluations < 0 or priced < evaluations):
        # choose NL by roulette on exp(7 r_k) (docs/fidelity.md §L2, step 1)
        k = roulette_index(level_weights(records, pressure), rng)
        nl = pool[k]
        previous = best_f
        m, best_f, finite = _level_generation(X, V, J, nl, w if harmonised else 1.0, phi, lower,
                                              upper, rng, buf, costs[priced:], best_x, best_f,
                                              kernel)
        if not finite:
            return t, False, best_f, w, nl, costs[:priced], rows[:t], bests[:t]
        # the chosen level's record (docs/fidelity.md §L2 step 5, §L6); the damping
        records[k] = relative_improvement(previous, best_f)
        w = w * damping
        rows[t], bests[t] = m, best_f
        priced += m
        t += 1
    return t, True, best_f, w, nl, costs[:priced], rows[:t], bests[:t]


def llso_iterations(params, state, rng: np.random.Generator, problem,
                    iterations: int | None, evaluations: int | None) -> Iterations | None:
    """The fused loop of LL-PSO on a terrain problem: generations of N - LS rows (LS by
    each generation's level number), stopping after the one that reaches ``evaluations``
    (at most ``CHUNK`` when ``iterations`` is None). None before the first ``tell``, with
    the numpy cost backend, or where the compiled roulette is not llso's here."""
    count = CHUNK if iterations is None else iterations
    if not state.initialised or count < 1 or problem.row_kernel() is None or \
            not swarm_kernel.draws_and_rules_agree():
        return None
    kernel = problem.row_kernel()[1]
    X, V, J = (np.array(a, dtype=np.float64, order="C") for a in
               (state.X, state.V, state.fitness))
    best_x, records = np.array(state.best_x, dtype=np.float64), state.records.astype(np.float64)
    done, finite, best_f, w, nl, costs, rows, bests = _llso_run(
        X, V, J, best_x, float(state.best_f), records,
        np.array(params.level_pool, dtype=np.int64), float(params.selection_pressure),
        bool(params.harmonised), float(state.w), float(params.inertia_damping),
        float(params.phi), np.ascontiguousarray(state.lower), np.ascontiguousarray(state.upper),
        rng, int(count), -1 if evaluations is None else int(evaluations), kernel)
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    if not done:
        return None
    state = evolve(state, X=X, V=V, fitness=J, best_x=best_x, best_f=float(best_f),
                   records=records, w=w, levels=int(nl), choice=-1, rows=None, pending_V=None,
                   iteration=state.iteration + done)
    return state, costs, rows, bests


@njit(cache=CACHE)
def _pair_generation(X, V, J, half0, half1, current, exemplar, q, perm0, perm1, R, w, phi,
                     lower, upper, buf, costs, best_x, best_f, kernel):
    """One TPCSO generation in place after the halves' permutations and r1, r2, r3 (R):
    (best_f, finite).

    The losers move a block of ``BLOCK`` at a time, each block priced and absorbed into X
    and J at once: a loser reads its own row and its winner's, never moved."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    # a_k from the positions before any update (``tpcso.phase_attractors``), the pairs
    targets = phase_targets(X, J, half0, half1, best_x, current, exemplar, q)
    win, lose, split = compete_pairs(perm0, perm1, J)
    m, dim = lose.shape[0], X.shape[1]
    x, y, z, out, work = block_scratch(dim)
    for lo in range(0, m, BLOCK):  # the block of losers lo..top-1
        top = min(m, lo + BLOCK)
        finite = True
        for r in range(lo, top):
            finite = learner_row(X, V, lose[r], win[r], targets[0 if r < split else 1], R, r,
                                 w, phi, lower, upper, buf[r - lo]) and finite
        if not finite:
            return best_f, False
        price_blocks(buf[:top - lo], costs[lo:top], x, y, z, out, work, spherical, start, end,
                     ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax,
                     cp)
        for r in range(lo, top):
            X[lose[r], :] = buf[r - lo, :]
            J[lose[r]] = costs[r]
    # the best so far (strict "<"): only the losers moved
    first = _first_least(costs)
    if costs[first] < best_f:
        best_f = costs[first]
        best_x[:] = X[lose[first], :]
    return best_f, True


@njit(cache=CACHE)
def _tpcso_run(X, V, J, best_x, best_f, half0, half1, resplit, phases, exemplar, q, harmonised,
               w, damping, phi, lower, upper, rng, kernel):
    """One TPCSO generation per entry of ``phases`` in place: (done, finite, best_f, w,
    the halves, costs, bests). Each generation draws as ``tpcso.ask`` does: the halves'
    resplit (``random_halves``), each half's permutation (``compete``), r1, r2, r3."""
    n, dim = X.shape
    iterations, m = phases.shape[0], half0.shape[0] // 2 + half1.shape[0] // 2
    buf = np.empty((BLOCK, dim))
    costs, bests = np.empty((iterations, m)), np.empty(iterations)
    for t in range(iterations):
        if resplit:  # rng.permutation(n), then each half's indices ascending
            perm = np.arange(n)
            shuffle(perm, rng)
            half0, half1 = np.sort(perm[:n // 2]), np.sort(perm[n // 2:])
        perm0, perm1 = half0.copy(), half1.copy()
        shuffle(perm0, rng)
        shuffle(perm1, rng)
        R = rng.random((3, m, dim))
        best_f, finite = _pair_generation(X, V, J, half0, half1, phases[t], exemplar, q, perm0,
                                          perm1, R, w if harmonised else 1.0, phi, lower,
                                          upper, buf, costs[t], best_x, best_f, kernel)
        if not finite:
            return t, False, best_f, w, half0, half1, costs[:t], bests[:t]
        bests[t] = best_f
        w = w * damping
    return iterations, True, best_f, w, half0, half1, costs, bests


def tpcso_iterations(params, state, rng: np.random.Generator, problem,
                     iterations: int | None, evaluations: int | None) -> Iterations | None:
    """The fused loop of TPCSO on a terrain problem: generations of the losers' rows. None
    before the first ``tell``, with the numpy cost backend, or where the compiled
    permutations or row means are not numpy's here."""
    from uavbench.algorithms.tpcso import phase

    m = sum(half.shape[0] // 2 for half in state.halves)  # the losers, N // 2 a generation
    count = iterations_left(CHUNK if iterations is None else iterations, evaluations, m)
    if not state.initialised or count < 1 or problem.row_kernel() is None or \
            state.X.shape[1] < 2 or not swarm_kernel.means_agree() or \
            not swarm_kernel.draws_and_rules_agree():
        return None
    kernel = problem.row_kernel()[1]
    X, V, J = (np.array(a, dtype=np.float64, order="C") for a in
               (state.X, state.V, state.fitness))
    best_x = np.array(state.best_x, dtype=np.float64)
    half0, half1 = (np.array(h, dtype=np.int64) for h in state.halves)
    phases = np.array([phase(params, state.iteration + t) for t in range(count)],
                      dtype=np.int64)
    done, finite, best_f, w, half0, half1, costs, bests = _tpcso_run(
        X, V, J, best_x, float(state.best_f), half0, half1, params.split == "resplit", phases,
        OTHER_BEST if params.phase2_exemplar == "other_best" else TOP_Q,
        1 if params.phase2_exemplar == "mean_of_bests" else int(params.top_q),
        bool(params.harmonised), float(state.w), float(params.inertia_damping),
        float(params.phi), np.ascontiguousarray(state.lower), np.ascontiguousarray(state.upper),
        rng, kernel)
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    state = evolve(state, X=X, V=V, fitness=J, best_x=best_x, best_f=float(best_f),
                   halves=(half0, half1), w=w, losers=None, pending_V=None,
                   iteration=state.iteration + done)
    return state, costs.reshape(-1), np.full(done, m, dtype=np.int64), bests
