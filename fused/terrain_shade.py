"""L-SHADE's and jSO's generations on the terrain problem, compiled with its cost (``fused.FUSED``).

The numbers of ``algorithms/lshade.py``'s and ``algorithms/jso.py``'s ask/tell, generation
by generation: each generation is the compiled ask of ``algorithms.shade_kernel``
(``ask_generation``: SHADE's parameters, jSO's stage clamps and F_w, current-to-pbest/1
with the midpoint repair, the binomial crossover, the archive's deletion keys), its trials
priced as one swarm by the terrain cost (``price_blocks``, what ``evaluate`` runs), then
the compiled tell (``tell_selection``: selection, archive, the memory update, LPSR,
truncation) and the best so far (strict "<"). The randoms are numba's ``Generator`` draws
(numpy's stream; the self-check of ``uavbench.numerics`` guards them), the sums numpy's
(``shade_kernel.sums_agree``).

The schedules draw nothing and read no cost, so each chunk's generations are planned in
Python first with the algorithms' own functions (``generation_numbers``, ``shade.next_size``):
the rows asked, p, jSO's clamps and F_w factor, N_{G+1}.

The loops link the cost kernel's, ``shade_kernel``'s and ``numerics.pairwise``'s compiled
functions: numba's cache of this file is used only while it is known to be compiled against
their present sources (``fused.terrain.cache_is_fresh``).
"""

from __future__ import annotations

from pathlib import Path
from types import ModuleType

import numpy as np
from numba import njit

from uavbench.algorithms import shade, shade_kernel
from uavbench.algorithms.base import evolve
from uavbench.algorithms.shade_kernel import ask_generation, tell_selection
from uavbench.fused import Iterations
from uavbench.fused.terrain import cache_is_fresh
from uavbench.numerics import pairwise
from uavbench.problems.terrain import kernel as cost_kernel
from uavbench.problems.terrain.kernel import block_scratch, price_blocks, rows_finite

HERE = Path(__file__).resolve()
LINKED = (HERE, Path(cost_kernel.__file__).resolve(), Path(shade_kernel.__file__).resolve(),
          Path(pairwise.__file__).resolve())
CACHE = cache_is_fresh(HERE.parent / "__pycache__" / f"{HERE.stem}.sources.sha256", HERE,
                       LINKED)


@njit(cache=CACHE)
def _shade_run(X, fitness, archive, memory_f, memory_cr, terminal, slot, lower, upper,
               best_f, rng, rows, p, cr_floor, f_cap, fw_factor, sizes, f_spread, cr_spread,
               averaged, fixed_last, archive_rate, kernel):
    """The planned generations (``rows``, ``p`` .. ``sizes``: one entry each) from the told
    population X: (done, finite, X, fitness, archive, M_F, M_CR, terminal, k, best_f,
    best row (-1: none better), costs, bests)."""
    (spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, variant, H, threats,
     zmin, zmax, cp) = kernel
    dim = X.shape[1]
    x, y, z, out, work = block_scratch(dim)
    costs, bests = np.empty(rows.sum()), np.empty(rows.shape[0])
    best_x, improved = np.empty(dim), False
    offset = 0
    for g in range(rows.shape[0]):
        # ask: the parameters, the trials and the deletion keys (shade_kernel.ask_generation)
        U, F, CR, keys = ask_generation(rng, X, fitness, archive, memory_f, memory_cr,
                                        terminal, lower, upper, p[g], cr_floor[g], f_cap[g],
                                        fw_factor[g], f_spread, cr_spread)
        n = U.shape[0]
        if not rows_finite(U, 0, n):  # the problem refuses a non-finite trial
            return (g, False, X, fitness, archive, memory_f, memory_cr, terminal, slot,
                    best_f, best_x, improved, costs[:offset], bests[:g])
        f = costs[offset:offset + n]
        price_blocks(U, f, x, y, z, out, work, spherical, start, end, ncols, nrows, zlo,
                     zhi, azimuth_from_y, variant, H, threats, zmin, zmax, cp)
        # tell: selection, archive, memory, LPSR to N_{G+1}, truncation
        (X, fitness, archive, memory_f, memory_cr, terminal, slot,
         first) = tell_selection(U, f, X, fitness, archive, F, CR, keys, memory_f, memory_cr,
                                 terminal, slot, averaged, fixed_last, sizes[g], archive_rate)
        # the best so far: replaced only on strict improvement (shade.with_best)
        if f[first] < best_f:
            best_f = f[first]
            best_x[:] = U[first]
            improved = True
        bests[g] = best_f
        offset += n
    return (rows.shape[0], True, X, fitness, archive, memory_f, memory_cr, terminal, slot,
            best_f, best_x, improved, costs, bests)


def plan(algorithm: ModuleType, params, state, iterations: int | None,
         evaluations: int | None) -> tuple[np.ndarray, ...]:
    """The chunk's generations, planned: (rows asked, p, CR floor, F cap, F_w factor,
    N_{G+1}), at most ``iterations`` of them, ending with the one whose rows reach
    ``evaluations`` (either may be None), as ask/tell would compute them one by one."""
    n, told, done = state.X.shape[0], state.evaluations, state.iteration
    numbers: list[tuple[float, ...]] = []
    rows: list[int] = []
    priced = 0
    while (iterations is None or len(rows) < iterations) and \
            (evaluations is None or priced < evaluations):
        numbers.append(algorithm.generation_numbers(params, told, done))
        told, done, priced = told + n, done + 1, priced + n
        rows.append(n)
        size = shade.next_size(state.n_init, params.min_population_size, told, done,
                               params.max_evaluations, params.iterations)
        numbers[-1] += (size,)
        n = min(n, size)
        if iterations is None and evaluations is None:
            break  # no budget left to plan by: one generation
    columns = list(zip(*numbers, strict=True)) if numbers else [[]] * 5
    return (np.array(rows, dtype=np.int64), *(np.array(c, dtype=np.float64)
                                              for c in columns[:4]),
            np.array(columns[4], dtype=np.int64))


def _iterations(algorithm: ModuleType, params, state, rng: np.random.Generator, problem,
                iterations: int | None, evaluations: int | None) -> Iterations | None:
    """Whole generations of ``algorithm`` (lshade or jso) on a terrain problem; None before
    the first ``tell``, between an ask and its tell, with the numpy cost backend, or where
    numpy's sums are not the compiled ones."""
    if not state.initialised or state.F is not None or problem.row_kernel() is None or \
            not shade_kernel.sums_agree():
        return None
    rows, p, cr_floor, f_cap, fw_factor, sizes = plan(algorithm, params, state, iterations,
                                                       evaluations)
    if not rows.size:
        return None
    kernel = problem.row_kernel()[1]
    C = np.ascontiguousarray
    (done, finite, X, fitness, archive, M_F, M_CR, terminal, slot, best_f, best_x, improved,
     costs, bests) = _shade_run(
        C(state.X, dtype=np.float64), C(state.fitness, dtype=np.float64),
        C(state.archive, dtype=np.float64), C(state.memory_f), C(state.memory_cr),
        C(state.cr_terminal), int(state.slot), C(state.lower), C(state.upper),
        float(state.best_f), rng, rows, p, cr_floor, f_cap, fw_factor, sizes,
        shade.SCALE_SPREAD, shade.CROSS_SPREAD, algorithm.MEMORY["averaged"],
        algorithm.MEMORY["fixed_last"], float(params.archive_rate), kernel)
    if not finite:
        raise ValueError(f"problem {problem.name!r}: X holds non-finite values (NaN or inf)")
    best = {"best_x": best_x, "best_f": float(best_f)} if improved else {}
    state = evolve(state, X=X, fitness=fitness, archive=archive, memory_f=M_F, memory_cr=M_CR,
                   cr_terminal=terminal, slot=int(slot),
                   evaluations=state.evaluations + int(rows[:done].sum()),
                   iteration=state.iteration + done, F=None, CR=None, deletion_keys=None,
                   **best)
    return state, costs, rows[:done], bests


def lshade_iterations(params, state, rng: np.random.Generator, problem, iterations: int | None,
                      evaluations: int | None) -> Iterations | None:
    """The fused loop of L-SHADE (``algorithms/lshade.py``) on a terrain problem."""
    from uavbench.algorithms import lshade

    return _iterations(lshade, params, state, rng, problem, iterations, evaluations)


def jso_iterations(params, state, rng: np.random.Generator, problem, iterations: int | None,
                   evaluations: int | None) -> Iterations | None:
    """The fused loop of jSO (``algorithms/jso.py``) on a terrain problem."""
    from uavbench.algorithms import jso

    return _iterations(jso, params, state, rng, problem, iterations, evaluations)
