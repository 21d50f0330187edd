"""FWL-PSO's, LL-PSO's and TPCSO's iterations on the terrain problem, compiled with its cost
(``fused.FUSED``).

The numbers of each algorithm's ask/tell, iteration by iteration, with every row priced by
the terrain problem's compiled cost (``problems.terrain.kernel.price_blocks``, what
``evaluate`` runs):

- FWL-PSO (``algorithms/fwlpso.py``): PSO's synchronous move (eqs. 15-18,
  ``terrain.move_particle``) towards the Fermat-Weber point, the personal bests (eq. 19),
  X_G (eqs. 11a, 12), the damping, then the next attractor from the elites
  (``swarm_kernel.fermat_weber_point``, eqs. 11, 13-14), the whole run in one call;
- LL-PSO (``algorithms/llso.py``): each generation's level number by numpy's roulette
  (``llso.roulette``, the C library's exp), then one call: the stable order, the learners'
  draws and moves (``swarm_kernel.level_learn_into``), their costs, the best so far; the
  record of the chosen level after it (``llso.relative_improvement``);
- TPCSO (``algorithms/tpcso.py``): each generation's attractors and pairs by numpy
  (``tpcso.phase_attractors``, ``tpcso.pairs``: its permutations), then one call: the
  losers' draws and moves (``swarm_kernel.pair_learn_into``), their costs, the best so far.

The draws are numba's ``Generator`` calls (numpy's stream; the self-check of
``uavbench.numerics`` guards them) or numpy's own, in the algorithms' order. These loops
link this file, ``fused/terrain.py``, the cost kernel and ``algorithms/swarm_kernel.py``;
numba's cache is used while it is known to be compiled against all four
(``terrain.cache_is_fresh``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from numba import njit

from uavbench.algorithms import swarm_kernel
from uavbench.algorithms.base import evolve
from uavbench.algorithms.swarm_kernel import (
    fermat_weber_point,
    level_learn_into,
    pair_learn_into,
)
from uavbench.fused import Iterations, iterations_left
from uavbench.fused.terrain import LINKED, cache_is_fresh, move_particle
from uavbench.problems.terrain.kernel import block_scratch, price_blocks

HERE = Path(__file__).resolve()
SOURCES = (HERE, *LINKED, Path(swarm_kernel.__file__).resolve())
CACHE = cache_is_fresh(HERE.parent / "__pycache__" / f"{HERE.stem}.sources.sha256", HERE,
                       SOURCES)


# ---- FWL-PSO -------------------------------------------------------------------------------


@njit(cache=CACHE)
def _fwl_run(X, V, Xp, Jp, attractor, best_x, w, damping, c1, c2, vmax, lower, upper, mirror,
             rng, iterations, kernel, elite_count, finite_pool, from_previous,
             weiszfeld_iterations, tol):
    """``iterations`` FWL-PSO iterations in place: (done, finite, w, costs, bests);
    ``attractor`` is the Fermat-Weber point F, ``best_x`` X_G."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    x, y, z, out, work = block_scratch(dim)
    costs, bests = np.empty((iterations, n)), np.empty(iterations)
    for t in range(iterations):
        # this iteration's randoms, R1 then R2 (eq. 15), as pso.draw_pair draws them
        R = rng.random((2, n, dim))
        finite = True
        for i in range(n):
            finite = move_particle(X, V, Xp, R[0], R[1], attractor, w, c1, c2, vmax, lower,
                                   upper, mirror, i) and finite
        if not finite:  # the problem refuses a non-finite candidate before pricing any
            return t, False, w, costs[:t], bests[:t]
        price_blocks(X, costs[t], x, y, z, out, work, spherical, start, end, ncols, nrows,
                     zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
        # personal bests, eq. (19), strict "<"
        for i in range(n):
            if costs[t, i] < Jp[i]:
                Jp[i] = costs[t, i]
                Xp[i, :] = X[i, :]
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


# ---- LL-PSO and TPCSO: one compiled call a generation -------------------------------------


@njit(cache=CACHE)
def _absorb(X, J, rows, X_new, costs, best_x, best_f):
    """The learners' new positions and costs into X and J (``tell``'s scatter), then the
    best so far: the first least new cost if strictly below ``best_f``. Returns best_f."""
    first = 0
    for r in range(rows.shape[0]):
        X[rows[r], :] = X_new[r, :]
        J[rows[r]] = costs[r]
        if costs[r] < costs[first]:
            first = r
    if costs[first] < best_f:
        best_f = costs[first]
        best_x[:] = X_new[first, :]
    return best_f


@njit(cache=CACHE)
def _level_generation(X, V, J, nl, w, phi, lower, upper, rng, kernel, X_new, costs, best_x,
                      best_f):
    """One LL-PSO generation in place after the roulette: (rows priced, best_f, finite)."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    n, dim = X.shape
    order = np.argsort(J, kind="mergesort")  # stable ascending, eq. (11a)'s order
    size = n // nl
    m = n - size
    if not level_learn_into(X, V, order, size, nl, w, phi, lower, upper, rng, X_new[:m]):
        return m, best_f, False
    x, y, z, out, work = block_scratch(dim)
    price_blocks(X_new[:m], costs[:m], x, y, z, out, work, spherical, start, end, ncols, nrows,
                 zlo, zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
    return m, _absorb(X, J, order[size:], X_new[:m], costs[:m], best_x, best_f), True


def llso_iterations(params, state, rng: np.random.Generator, problem,
                    iterations: int | None, evaluations: int | None) -> Iterations | None:
    """The fused loop of LL-PSO on a terrain problem: generations of N - LS rows (LS by
    each generation's level number), stopping after the one that reaches ``evaluations``.
    None before the first ``tell`` or with the numpy cost backend."""
    from uavbench.algorithms.llso import level_probabilities, relative_improvement, roulette

    if not state.initialised or problem.row_kernel() is None or \
            (iterations is not None and iterations < 1):
        return None
    kernel = problem.row_kernel()[1]
    X, V, J = (np.array(a, dtype=np.float64, order="C") for a in
               (state.X, state.V, state.fitness))
    best_x, best_f = np.array(state.best_x, dtype=np.float64), float(state.best_f)
    records, w, nl = state.records.copy(), float(state.w), state.levels
    lower, upper = np.ascontiguousarray(state.lower), np.ascontiguousarray(state.upper)
    X_new, phi = np.empty_like(X), float(params.phi)
    costs, rows, bests = [], [], []
    while (iterations is None or len(rows) < iterations) and \
            (evaluations is None or sum(rows) < evaluations):
        # choose NL by roulette on exp(7 r_k) (docs/fidelity.md §L2, step 1)
        k = roulette(level_probabilities(records, params.selection_pressure), rng)
        nl = params.level_pool[k]
        priced = np.empty(X.shape[0])
        previous = best_f
        m, best_f, finite = _level_generation(X, V, J, nl, w if params.harmonised else 1.0,
                                              phi, lower, upper, rng, kernel, X_new, priced,
                                              best_x, best_f)
        if not finite:
            raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
        # the chosen level's record (docs/fidelity.md §L2 step 5, §L6); the damping
        records[k] = relative_improvement(previous, best_f)
        w = w * params.inertia_damping
        costs.append(priced[:m])
        rows.append(m)
        bests.append(best_f)
    if not rows:
        return None
    state = evolve(state, X=X, V=V, fitness=J, best_x=best_x, best_f=float(best_f),
                   records=records, w=w, levels=nl, choice=-1, rows=None, pending_V=None,
                   iteration=state.iteration + len(rows))
    return state, np.concatenate(costs), np.array(rows, dtype=np.int64), np.array(bests)


@njit(cache=CACHE)
def _pair_generation(X, V, J, win, lose, split, targets, w, phi, lower, upper, rng, kernel,
                     X_new, costs, best_x, best_f):
    """One TPCSO generation in place after the pairing: (best_f, finite)."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    if not pair_learn_into(X, V, win, lose, split, targets, w, phi, lower, upper, rng, X_new):
        return best_f, False
    x, y, z, out, work = block_scratch(X.shape[1])
    price_blocks(X_new, costs, x, y, z, out, work, spherical, start, end, ncols, nrows, zlo,
                 zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
    return _absorb(X, J, lose, X_new, costs, best_x, best_f), True


def tpcso_iterations(params, state, rng: np.random.Generator, problem,
                     iterations: int | None, evaluations: int | None) -> Iterations | None:
    """The fused loop of TPCSO on a terrain problem: generations of the losers' rows. None
    before the first ``tell`` or with the numpy cost backend."""
    from uavbench.algorithms.tpcso import pairs, phase, phase_attractors, random_halves

    n = state.X.shape[0]
    m = sum(half.shape[0] // 2 for half in state.halves)  # the losers, N // 2 a generation
    count = iterations_left(iterations, evaluations, m)
    if not state.initialised or count < 1 or problem.row_kernel() is None:
        return None
    kernel = problem.row_kernel()[1]
    X, V, J = (np.array(a, dtype=np.float64, order="C") for a in
               (state.X, state.V, state.fitness))
    best_x, best_f = np.array(state.best_x, dtype=np.float64), float(state.best_f)
    lower, upper = np.ascontiguousarray(state.lower), np.ascontiguousarray(state.upper)
    # the state the numpy steps read: X, J and X_G change in place
    work = evolve(state, X=X, V=V, fitness=J, best_x=best_x)
    X_new, w, phi = np.empty((m, X.shape[1])), float(state.w), float(params.phi)
    costs, bests = np.empty((count, m)), np.empty(count)
    for t in range(count):
        if params.split == "resplit":
            work = evolve(work, halves=random_halves(n, rng))
        targets = phase_attractors(params, work, phase(params, state.iteration + t))
        win, lose, split = pairs(work, rng)
        best_f, finite = _pair_generation(X, V, J, win, lose, split,
                                          np.ascontiguousarray(targets, dtype=np.float64),
                                          w if params.harmonised else 1.0, phi, lower, upper,
                                          rng, kernel, X_new, costs[t], best_x, best_f)
        if not finite:
            raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
        bests[t] = best_f
        w = w * params.inertia_damping
    state = evolve(state, X=X, V=V, fitness=J, best_x=best_x, best_f=float(best_f),
                   halves=work.halves, w=w, losers=None, pending_V=None,
                   iteration=state.iteration + count)
    return state, costs.reshape(-1), np.full(count, m, dtype=np.int64), bests
