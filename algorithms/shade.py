"""The success-history DE machinery that L-SHADE and jSO share (SHADE lineage).

Sources, cited below by short name:

- SHADE: R. Tanabe, A. Fukunaga, "Success-history based parameter adaptation for
  differential evolution", IEEE CEC 2013 (historical memories M_CR, M_F of size H,
  current-to-pbest/1/bin with an external archive, the midpoint bound repair);
- L-SHADE: R. Tanabe, A. Fukunaga, "Improving the search performance of SHADE using linear
  population size reduction", IEEE CEC 2014 (LPSR, the weighted Lehmer mean for both
  memories, the terminal value of M_CR);
- jSO: J. Brest, M. S. Maucec, B. Boskovic, "Single objective real-parameter optimization:
  algorithm jSO", IEEE CEC 2017 (built on iL-SHADE: the memory update averaged with the old
  entry, a last slot fixed at 0.9).

One generation is batched: ``ask`` returns the whole trial population, ``tell`` selects,
archives, updates the memories and shrinks the population. ``tell`` draws no randoms: the
archive's random deletions use keys drawn in ``ask`` (``State.deletion_keys``). Where kernels
are on, ``ask`` and ``tell`` run compiled (``compiled``: ``algorithms.shade_kernel``, the
same draws and numbers in one call each); the numpy functions here are the reference.

Horizon: the schedules run on the fraction of the run spent, ``progress`` = nfe / max_nfe
(the papers' clock) when ``max_evaluations`` is set, generations / ``iterations`` when the
budget is in iterations, the larger of the two when both are (the runner stops at the
first one hit). Infinite costs (+inf: an infeasible path) are ordinary values here: sorts
are stable, ``f(u) <= f(x)`` lets a trial replace an equally infeasible parent, and an
improvement from +inf to a finite cost weighs more than any finite one (``improvement_weights``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from uavbench.algorithms.base import StateBase, as_bounds, evolve, stable_order, uniform_in_box
from uavbench.algorithms.de import binomial_mask
from uavbench.checks import check_positive_int
from uavbench.numerics import kernels_enabled

SCALE_SPREAD = 0.1     # SHADE: F_i = randc(M_F,r, 0.1), a Cauchy of scale 0.1
CROSS_SPREAD = 0.1     # SHADE: CR_i = randn(M_CR,r, 0.1), a normal of deviation 0.1


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    X: np.ndarray                         # population P (N, D)
    fitness: np.ndarray                   # its costs (N,)
    archive: np.ndarray                   # external archive A (|A|, D) of replaced parents
    memory_f: np.ndarray                  # M_F (H,)
    memory_cr: np.ndarray                 # M_CR (H,)
    cr_terminal: np.ndarray               # M_CR,k = terminal value (L-SHADE): CR_i = 0 (H,)
    slot: int = 0                         # k, the next memory entry to update
    n_init: int                           # N_init of the LPSR schedule
    evaluations: int = 0                  # nfe: every row told so far
    F: np.ndarray | None = None           # the asked generation's F_i (N,)
    CR: np.ndarray | None = None          # its CR_i (N,)
    deletion_keys: np.ndarray | None = None  # random keys of the archive's deletions


# ---- horizon and schedules ------------------------------------------------------------------


def check_horizon(owner: str, iterations: object, max_evaluations: object) -> None:
    """Each horizon a positive integer or None (None: the run's, filled by the runner)."""
    for field, value in (("iterations", iterations), ("max_evaluations", max_evaluations)):
        if value is not None:
            check_positive_int(owner, field, value, 1)


def require_horizon(owner: str, iterations: int | None, max_evaluations: int | None) -> None:
    """At ``init``: the schedules need a horizon. The runner fills both from the run's
    budget (``experiments.runner.with_horizon``); calling ``init`` without a runner needs
    one set by hand."""
    if iterations is None and max_evaluations is None:
        raise ValueError(f"{owner}.iterations / {owner}.max_evaluations: the schedules need a "
                         "horizon; run through the runner (it fills them from the budget) or "
                         "set one, got both null")


def check_population(owner: str, population_size: object, min_population_size: int) -> None:
    check_positive_int(owner, "min_population_size", min_population_size, 4)
    if population_size is not None:
        check_positive_int(owner, "population_size", population_size, min_population_size)


def progress(evaluations: int, iteration: int, max_evaluations: int | None,
             iterations: int | None) -> float:
    """The fraction of the run spent, nfe / max_nfe or g / G (the larger), capped at 1."""
    if max_evaluations and iterations:
        return min(1.0, max(evaluations / max_evaluations, iteration / iterations))
    return min(1.0, evaluations / max_evaluations if max_evaluations else iteration / iterations)


def round_half_up(x: float) -> int:
    return math.floor(x + 0.5)


def linear_size(n_init: int, n_min: int, spent: float) -> int:
    """L-SHADE LPSR: N_{G+1} = round((N_min - N_init) / MAX_NFE * NFE + N_init)."""
    return round_half_up(n_init + (n_min - n_init) * spent)


def next_size(n_init: int, n_min: int, evaluations: int, iteration: int,
              max_evaluations: int | None, iterations: int | None) -> int:
    """N_{G+1} after ``evaluations`` rows and ``iteration`` generations told: ``linear_size``
    at the fraction of the run spent, at least N_min (L-SHADE LPSR)."""
    return max(n_min, linear_size(n_init, n_min, progress(evaluations, iteration,
                                                          max_evaluations, iterations)))


# ---- parameter sampling (SHADE) --------------------------------------------------------------


def draw_slots(rng: np.random.Generator, n: int, size: int) -> np.ndarray:
    """r_i uniform in {0..size-1}: the memory entry each individual samples from (SHADE)."""
    return rng.integers(0, size, size=n)


def sample_cr(rng: np.random.Generator, mean: np.ndarray, terminal: np.ndarray) -> np.ndarray:
    """SHADE: CR_i = randn(M_CR,r, 0.1) clipped to [0, 1]; 0 where M_CR,r is terminal (L-SHADE)."""
    cr = np.clip(rng.normal(mean, CROSS_SPREAD), 0.0, 1.0)
    return np.where(terminal, 0.0, cr)


def sample_f(rng: np.random.Generator, mean: np.ndarray) -> np.ndarray:
    """SHADE: F_i = randc(M_F,r, 0.1); redrawn while F_i <= 0, truncated to 1 if F_i > 1."""
    F = mean + SCALE_SPREAD * rng.standard_cauchy(mean.shape)
    bad = F <= 0.0
    while bad.any():  # only the few non-positive draws, redrawn together
        F[bad] = mean[bad] + SCALE_SPREAD * rng.standard_cauchy(int(bad.sum()))
        bad = F <= 0.0
    return np.minimum(F, 1.0)


def sample_parameters(rng: np.random.Generator, state: State) -> tuple[np.ndarray, np.ndarray]:
    """SHADE: a random memory entry r_i per individual, then CR_i and F_i from it: (F, CR)."""
    slots = draw_slots(rng, state.X.shape[0], state.memory_f.shape[0])
    CR = sample_cr(rng, state.memory_cr[slots], state.cr_terminal[slots])
    return sample_f(rng, state.memory_f[slots]), CR


# ---- mutation, repair, crossover (current-to-pbest/1/bin) -------------------------------------


def shift_past(r: np.ndarray, taken: np.ndarray) -> np.ndarray:
    """Map r, uniform over the pool less the k distinct ``taken`` values of its row, onto the
    pool: step past each taken value in ascending order (each skip may expose the next)."""
    for col in np.sort(taken, axis=1).T:
        r = r + (r >= col)
    return r


def draw_donors(rng: np.random.Generator, n: int, archive_size: int) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """SHADE: r1 from P \\ {i}; r2 from P u A \\ {i, r1} (index >= n: the archive).

    Each is drawn uniform over the n - 1 and n + |A| - 2 candidates left, then shifted past
    the taken indices (``shift_past``)."""
    draw1 = rng.integers(0, n - 1, size=n)
    draw2 = rng.integers(0, n + archive_size - 2, size=n)
    i = np.arange(n)[:, None]
    r1 = shift_past(draw1, i)
    return r1, shift_past(draw2, np.column_stack([i, r1]))


def draw_pbest(rng: np.random.Generator, fitness: np.ndarray, p: float | np.ndarray) -> np.ndarray:
    """SHADE: x_pbest uniform among the round(N p) best (at least 2), per individual."""
    n = fitness.shape[0]
    count = np.maximum(2, np.floor(n * np.asarray(p, dtype=float) + 0.5)).astype(int)
    picks = rng.random(n)  # U[0,1) per individual
    return stable_order(fitness)[(picks * np.minimum(count, n)).astype(int)]


def current_to_pbest(X: np.ndarray, pool: np.ndarray, pbest: np.ndarray, r1: np.ndarray,
                     r2: np.ndarray, F: np.ndarray, Fw: np.ndarray) -> np.ndarray:
    """SHADE current-to-pbest/1: v_i = x_i + F_i (x_pbest - x_i) + F_i (x_r1 - x_r2);
    jSO current-to-pBest-w/1 weights the first difference with F_w instead of F_i."""
    return X + Fw[:, None] * (X[pbest] - X) + F[:, None] * (X[r1] - pool[r2])


def midpoint_repair(V: np.ndarray, X: np.ndarray, lower: np.ndarray,
                    upper: np.ndarray) -> np.ndarray:
    """SHADE bound handling: v_j = (lower_j + x_ij) / 2 below, (upper_j + x_ij) / 2 above."""
    V = np.where(V < lower, (lower + X) / 2.0, V)
    return np.where(V > upper, (upper + X) / 2.0, V)


def trials(rng: np.random.Generator, state: State, F: np.ndarray, Fw: np.ndarray,
           CR: np.ndarray, p: float) -> np.ndarray:
    """One generation's trial vectors: pbest, donors, mutation, repair, binomial crossover."""
    X, n = state.X, state.X.shape[0]
    pbest = draw_pbest(rng, state.fitness, p)
    r1, r2 = draw_donors(rng, n, state.archive.shape[0])
    V = current_to_pbest(X, np.vstack([X, state.archive]), pbest, r1, r2, F, Fw)
    V = midpoint_repair(V, X, state.lower, state.upper)
    # binomial crossover: u_ij = v_ij if rand_ij <= CR_i or j = j_rand, else x_ij (SHADE)
    return np.where(binomial_mask(rng, n, X.shape[1], CR[:, None]), V, X)


def generation(rng: np.random.Generator, state: State, F: np.ndarray, Fw: np.ndarray,
               CR: np.ndarray, p: float) -> tuple[np.ndarray, np.ndarray]:
    """(``trials``, the archive's deletion keys U[0,1) (|A| + N,)), drawn in that order.
    ``tell`` draws nothing: it reads the keys."""
    U = trials(rng, state, F, Fw, CR, p)
    return U, rng.random(state.archive.shape[0] + state.X.shape[0])


# ---- memory, archive, population (tell) -----------------------------------------------------


def improvement_weights(f_old: np.ndarray, f_new: np.ndarray) -> np.ndarray:
    """SHADE weights w_k = |f_old - f_new| / sum |f_old - f_new| over the successes.

    inf guard (our choice; the papers assume finite costs): an infeasible parent (+inf)
    replaced by a feasible trial is an infinite improvement. When any improvement is
    infinite the infinite ones share the weight equally and the finite ones get 0 (the
    limit of each infinite improvement being one equal, dominating number), so inf - inf
    and inf / inf are never formed."""
    infinite = np.isinf(f_old) & np.isfinite(f_new)
    if infinite.any():
        return infinite / infinite.sum()
    delta = np.abs(f_old - f_new)
    return delta / delta.sum()


def lehmer_mean(values: np.ndarray, weights: np.ndarray) -> float:
    """L-SHADE weighted Lehmer mean: mean_WL(S) = sum w_k S_k^2 / sum w_k S_k."""
    return float(np.sum(weights * values**2) / np.sum(weights * values))


def update_memory(state: State, S_F: np.ndarray, S_CR: np.ndarray, weights: np.ndarray, *,
                  averaged: bool, fixed_last: bool) -> State:
    """Write entry k from this generation's successes, then advance k (SHADE; L-SHADE).

    L-SHADE: M_F,k = mean_WL(S_F); M_CR,k = mean_WL(S_CR), or the terminal value if it
    already is or if max(S_CR) = 0 (it stays so). iL-SHADE / jSO (``averaged``): each new
    value is averaged with the old, (mean_WL + M_k) / 2. jSO (``fixed_last``): the last
    entry is never written; k cycles over the other H - 1."""
    if S_F.size == 0:  # no success: the memory and k are unchanged
        return state
    k = state.slot
    M_F, M_CR, terminal = state.memory_f.copy(), state.memory_cr.copy(), state.cr_terminal.copy()
    new_f = lehmer_mean(S_F, weights)
    M_F[k] = (new_f + M_F[k]) / 2.0 if averaged else new_f
    # terminal also when the weighted successes all had CR = 0 (inf guard: weight 0 elsewhere)
    if terminal[k] or S_CR.max() == 0.0 or np.sum(weights * S_CR) == 0.0:
        terminal[k] = True
    else:
        new_cr = lehmer_mean(S_CR, weights)
        M_CR[k] = (new_cr + M_CR[k]) / 2.0 if averaged else new_cr
    cycle = M_F.shape[0] - 1 if fixed_last else M_F.shape[0]
    return evolve(state, memory_f=M_F, memory_cr=M_CR, cr_terminal=terminal,
                   slot=(k + 1) % cycle)


def truncate_archive(archive: np.ndarray, keys: np.ndarray, capacity: int) -> np.ndarray:
    """Random deletion down to ``capacity`` (SHADE): keep the rows with the smallest keys
    (i.i.d. uniform, drawn in ``ask``), i.e. a uniformly random subset, in their order."""
    if archive.shape[0] <= capacity:
        return archive
    keep = np.sort(stable_order(keys[:archive.shape[0]])[:capacity])
    return archive[keep]


def keep_best(X: np.ndarray, fitness: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """L-SHADE LPSR: delete the N_G - N_{G+1} worst (ties: the later ones), keep the order."""
    if n >= X.shape[0]:
        return X, fitness
    keep = np.sort(stable_order(fitness)[:n])
    return X[keep], fitness[keep]


# ---- the compiled generation (``algorithms.shade_kernel``) ---------------------------------


def compiled() -> ModuleType | None:
    """``algorithms.shade_kernel`` where the compiled generation may run: kernels on
    (``UAVBENCH_KERNELS``) and its draws and sums numpy's here; else None (numpy's path)."""
    if not kernels_enabled():
        return None
    from uavbench.algorithms import shade_kernel  # numba loads on first use

    return shade_kernel if shade_kernel.agrees() else None


def compiled_ask(kernel: ModuleType, rng: np.random.Generator, state: State, p: float,
                 cr_floor: float = -math.inf, f_cap: float = math.inf,
                 fw_factor: float = 1.0) -> tuple[State, np.ndarray]:
    """``sample_parameters`` then ``generation`` in one compiled call, the same draws and
    numbers: (the state with F, CR and the deletion keys, the trials). jSO's stage clamps
    CR_i = max(CR_i, cr_floor), F_i = min(F_i, f_cap) and F_w = fw_factor F_i come between
    (their defaults change nothing: L-SHADE)."""
    U, F, CR, keys = kernel.ask_generation(
        rng, state.X, state.fitness, state.archive, state.memory_f, state.memory_cr,
        state.cr_terminal, state.lower, state.upper, float(p), float(cr_floor), float(f_cap),
        float(fw_factor), SCALE_SPREAD, CROSS_SPREAD)
    return evolve(state, F=F, CR=CR, deletion_keys=keys), U


# ---- the shared init / tell -----------------------------------------------------------------


def initial_state(lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator, n_init: int,
                  memory_size: int, f_init: float, cr_init: float,
                  fixed_value: float | None = None) -> tuple[State, np.ndarray]:
    """Uniform P_0 in the box, empty archive, M_F = f_init, M_CR = cr_init (jSO: the last
    entry set to ``fixed_value``)."""
    lower, upper = as_bounds(lower, upper)
    X = uniform_in_box(rng, lower, upper, n_init)
    M_F, M_CR = np.full(memory_size, float(f_init)), np.full(memory_size, float(cr_init))
    if fixed_value is not None:
        M_F[-1] = M_CR[-1] = fixed_value
    state = State(lower=lower, upper=upper, best_x=X[0], X=X, fitness=np.full(n_init, np.inf),
                  archive=np.empty((0, X.shape[1])), memory_f=M_F, memory_cr=M_CR,
                  cr_terminal=np.zeros(memory_size, dtype=bool), n_init=n_init)
    return state, X


def with_best(state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    """The best so far: replaced only on strict improvement (first of ties)."""
    first = stable_order(fitness)[0]
    if fitness[first] < state.best_f or not state.initialised:
        return evolve(state, best_x=X[first], best_f=float(fitness[first]))
    return state


def tell_generation(state: State, U: np.ndarray, fitness: np.ndarray, *, n_min: int,
                    archive_rate: float, averaged: bool, fixed_last: bool,
                    max_evaluations: int | None, iterations: int | None) -> State:
    """Selection, archive, memory update and LPSR after one generation (L-SHADE Alg. 1)."""
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:
        state = with_best(state, U, fitness)
        return evolve(state, X=U, fitness=fitness, evaluations=U.shape[0], initialised=True)
    evaluations, iteration = state.evaluations + U.shape[0], state.iteration + 1
    # LPSR: the next population size from the fraction of the run spent; |A| = r_arc N
    n_next = next_size(state.n_init, n_min, evaluations, iteration, max_evaluations, iterations)
    kernel = compiled()
    if kernel is not None:
        return compiled_tell(kernel, state, U, fitness, n_next, archive_rate=archive_rate,
                             averaged=averaged, fixed_last=fixed_last)
    old = state.fitness
    # selection: u_i replaces x_i if f(u_i) <= f(x_i); a strict improvement is a success
    replaced, success = fitness <= old, fitness < old
    X = np.where(replaced[:, None], U, state.X)
    J = np.where(replaced, fitness, old)
    # the parents beaten strictly join the archive; S_F, S_CR and the weights, eq. of SHADE
    archive = np.vstack([state.archive, state.X[success]])
    weights = improvement_weights(old[success], fitness[success]) if success.any() else \
        np.empty(0)
    state = update_memory(state, state.F[success], state.CR[success], weights,
                          averaged=averaged, fixed_last=fixed_last)
    state = with_best(state, U, fitness)
    X, J = keep_best(X, J, n_next)
    capacity = round_half_up(archive_rate * X.shape[0])
    archive = truncate_archive(archive, state.deletion_keys, capacity)
    return evolve(state, X=X, fitness=J, archive=archive, evaluations=evaluations,
                  iteration=iteration, F=None, CR=None, deletion_keys=None)


def compiled_tell(kernel: ModuleType, state: State, U: np.ndarray, fitness: np.ndarray,
                  n_next: int, *, archive_rate: float, averaged: bool,
                  fixed_last: bool) -> State:
    """``tell_generation`` after the first population in one compiled call (selection,
    archive, memory update, LPSR to ``n_next``, archive truncation): the same state."""
    U = np.ascontiguousarray(U, dtype=np.float64)
    fitness = np.ascontiguousarray(fitness, dtype=np.float64)
    X, J, archive, M_F, M_CR, terminal, slot, first = kernel.tell_selection(
        U, fitness, state.X, state.fitness, state.archive, state.F, state.CR,
        state.deletion_keys, state.memory_f, state.memory_cr, state.cr_terminal, state.slot,
        averaged, fixed_last, n_next, float(archive_rate))
    best = {"best_x": U[first], "best_f": float(fitness[first])} \
        if fitness[first] < state.best_f else {}
    return evolve(state, X=X, fitness=J, archive=archive, memory_f=M_F, memory_cr=M_CR,
                  cr_terminal=terminal, slot=slot, evaluations=state.evaluations + U.shape[0],
                  iteration=state.iteration + 1, F=None, CR=None, deletion_keys=None, **best)
