"""DE: differential evolution, DE/rand/1/bin.

R. Storn, K. Price, "Differential evolution - a simple and efficient heuristic for global
optimization over continuous spaces", J. Global Optimization 11 (1997) 341-359 (most likely
the FWL-PSO paper's baseline "DE [45]"), with the defaults of the Yarpiz YPEA107 code that
the paper's code lineage is built on (docs/fidelity.md §D1): a scale vector
beta ~ U(0.2, 0.8)^D redrawn per mutant, pCR = 0.2, clipping after mutation, strict "<"
selection and in-place (asynchronous) replacement.

In-place replacement is exact and batched. A generation's donors and randoms are drawn up
front. With ``batching: exact`` (the default) the targets are asked in the largest groups
whose trials cannot depend on one another: a group ends before the first target with a
donor among the group's earlier targets, so every trial sees what the target-by-target loop
shows it and every row asked is counted. With ``batching: speculative`` (for cheap
problems: fewer, larger asks) the trials of all targets not yet settled are asked at once;
after their evaluation the batch is cut just before the first target with a donor among the
batch's earlier targets that was really replaced, and the rest are discarded unseen
(``State.discarded``) and asked again. Both equal the sequential loop with N function
evaluations per generation.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavbench.algorithms.base import (
    Algorithm,
    StateBase,
    as_bounds,
    clip_to_box,
    evolve,
    first_best,
    uniform_in_box,
)
from uavbench.checks import check_choice, check_positive_int, check_range


@dataclass(frozen=True)
class Params:
    population_size: int = 500            # nPop (FWL-PSO Table 1 N; needs >= 4 for a, b, c != i)
    scale_min: float = 0.2                # beta_min: beta ~ U(beta_min, beta_max)^D (YPEA107)
    scale_max: float = 0.8                # beta_max (F = 0.5 fixed: scale_min = scale_max = 0.5)
    crossover_rate: float = 0.2           # pCR (YPEA107; Storn-Price / PlatEMO CR = 0.9)
    selection: str = "strict"             # "strict" <, or "non_strict" <= (docs/fidelity.md §D3)
    replacement: str = "in_place"         # "in_place" (YPEA107, asynchronous) | "generational"
    batching: str = "exact"               # in place: "exact" groups | "speculative" (discards)

    def __post_init__(self) -> None:
        check_positive_int("de", "population_size", self.population_size, 4)
        check_range("de", "scale_min", self.scale_min, 0.0, 2.0)
        check_range("de", "scale_max", self.scale_max, 0.0, 2.0)
        if self.scale_min > self.scale_max:
            raise ValueError(f"de.scale_min: must be <= scale_max ({self.scale_max}), "
                             f"got {self.scale_min}")
        check_range("de", "crossover_rate", self.crossover_rate, 0.0, 1.0)
        check_choice("de", "selection", self.selection, ("strict", "non_strict"))
        check_choice("de", "replacement", self.replacement, ("in_place", "generational"))
        check_choice("de", "batching", self.batching, ("exact", "speculative"))


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    X: np.ndarray                         # population (N, D)
    fitness: np.ndarray                   # its costs (N,)
    cursor: int = 0                       # in-place mode: first target of the next chunk
    donors: np.ndarray | None = None      # this generation's (a, b, c) per target, (N, 3)
    scale: np.ndarray | None = None       # this generation's beta per target, (N, D)
    cross: np.ndarray | None = None       # this generation's crossover mask, (N, D)
    pending: slice | None = None          # the targets whose trials were last asked


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    # uniform initial population in the box (as eq. 7)
    X = uniform_in_box(rng, lower, upper, params.population_size)
    state = State(lower=lower, upper=upper, X=X, fitness=np.full(X.shape[0], np.inf),
                  best_x=X[0], best_f=np.inf)
    return state, X


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    n = state.X.shape[0]
    if state.cursor == 0:  # a new generation: all its donors and randoms, drawn up front
        donors, scale, cross = draw_generation(params, n, state.X.shape[1], rng)
    else:
        donors, scale, cross = state.donors, state.scale, state.cross
    # generational: the whole generation; in place: every target not yet settled, or (exact)
    # those up to the first whose donors include an earlier one of them
    if params.replacement == "generational":
        rows = slice(0, n)
    elif params.batching == "exact":
        rows = slice(state.cursor, exact_group_end(donors, state.cursor))
    else:
        rows = slice(state.cursor, n)
    U = trial_vectors(state.X, rows, donors, scale, cross, state.lower, state.upper)
    return evolve(state, donors=donors, scale=scale, cross=cross, pending=rows), U


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:
        first = first_best(fitness)
        return evolve(state, X=X, fitness=fitness, best_x=X[first],
                       best_f=float(fitness[first]), initialised=True)
    rows = state.pending
    in_place = params.replacement == "in_place" and state.donors is not None
    # greedy selection (strict "<", YPEA107, or "<=", Storn's code), in place: the prefix of
    # trials that saw what the sequential loop shows them
    P, J, kept, first = settle(state.X, state.fitness, X, fitness, rows.start,
                               state.donors if in_place else None,
                               params.selection == "strict")
    changes = {"X": P, "fitness": J, "pending": None, "cursor": rows.start + kept,
               "discarded": state.discarded + (len(fitness) - kept if in_place else 0)}
    # best solution: the first trial of the chunk that beats it (strict "<", YPEA107)
    if fitness[first] < state.best_f:
        changes.update(best_x=X[first], best_f=float(fitness[first]))
    if rows.start + kept == P.shape[0]:  # the generation is complete
        changes.update(cursor=0, donors=None, scale=None, cross=None,
                       iteration=state.iteration + 1)
    return evolve(state, **changes)


def exact_group_end(donors: np.ndarray, start: int) -> int:
    """The end of the exact group from target ``start``: the first later target with a donor
    among the group's earlier targets (start .. itself - 1), else N. No trial of the group
    depends on the selection of another, so they are priced together and all kept."""
    targets = np.arange(start, donors.shape[0])
    later = donors[start:]
    inside = ((later >= start) & (later < targets[:, None])).any(axis=1)
    inside[0] = False  # the first target's donors are settled or not yet reached
    hits = np.flatnonzero(inside)
    return start + (int(hits[0]) if hits.size else targets.shape[0])


def distinct_others(rng: np.random.Generator, n: int, k: int) -> np.ndarray:
    """(n, k) indices: row i holds k distinct values of {0..n-1} \\ {i}, uniformly drawn.

    Value j is drawn from the n - 1 - j candidates left, then shifted past the indices
    already taken (i and the earlier draws) in ascending order.
    """
    out = np.empty((n, k), dtype=np.int64)
    ascending = [np.arange(n)]  # the indices taken so far, a column each, in ascending order
    for j in range(k):  # k (= 3) draws, each vectorised over the population
        r = rng.integers(0, n - 1 - j, size=n)
        for col in ascending:  # ascending: each skip may expose the next
            r += r >= col
        out[:, j] = r
        if j + 1 < k:  # r into the ascending columns (a min/max insertion, no sort)
            carry, merged = r, []
            for col in ascending:
                merged.append(np.minimum(col, carry))
                carry = np.maximum(col, carry)
            ascending = [*merged, carry]
    return out


def draw_generation(params: Params, n: int, dim: int,
                    rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One generation's randoms, in this order: donors, beta, crossover mask (with j_rand)."""
    # donors a, b, c distinct and != i (DE/rand/1)
    donors = distinct_others(rng, n, 3)
    # scale vector beta ~ U(beta_min, beta_max)^D per mutant (YPEA107)
    scale = params.scale_min + (params.scale_max - params.scale_min) * rng.random((n, dim))
    return donors, scale, binomial_mask(rng, n, dim, params.crossover_rate)


def binomial_mask(rng: np.random.Generator, n: int, dim: int,
                  rate: float | np.ndarray) -> np.ndarray:
    """Binomial crossover: the mutant where U[0,1) <= CR, and at j_rand (docs/fidelity.md §D1).

    U[0,1) (n, D) is drawn first, then j_rand (n,); ``rate`` is one CR, or one per row or
    entry (SHADE's), broadcast against (n, D).
    """
    cross = rng.random((n, dim)) <= rate
    cross[np.arange(n), rng.integers(0, dim, size=n)] = True
    return cross


def exact_prefix(donors: np.ndarray, start: int, accept: np.ndarray) -> int:
    """How many trials from ``start`` are exact: up to the first target with a donor among
    the batch's earlier targets whose trial was accepted (replaced it in place)."""
    n = donors.shape[0]
    replaced = np.zeros(n, dtype=bool)
    replaced[start:start + accept.shape[0]] = accept
    i = np.arange(start, start + accept.shape[0])
    D = donors[start:start + accept.shape[0]]
    stale = ((D >= start) & (D < i[:, None]) & replaced[D]).any(axis=1)
    hits = np.flatnonzero(stale)
    return int(hits[0]) if hits.size else accept.shape[0]


def trial_vectors(X: np.ndarray, rows: slice, donors: np.ndarray, scale: np.ndarray,
                  cross: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Trials u_i of the targets in ``rows`` against the population ``X`` (docs/fidelity.md §D1)."""
    a, b, c = donors[rows].T
    # mutation y = x_a + beta o (x_b - x_c), clipped to the box (YPEA107)
    Y = clip_to_box(X[a] + scale[rows] * (X[b] - X[c]), lower, upper)
    # binomial crossover with the target
    return np.where(cross[rows], Y, X[rows])


def settle(P: np.ndarray, J: np.ndarray, U: np.ndarray, f_trials: np.ndarray, start: int,
           donors: np.ndarray | None, strict: bool) -> tuple[np.ndarray, np.ndarray, int, int]:
    """Trials U of targets start.. priced f_trials: greedy selection (strict "<" or "<="),
    where ``donors`` is given only the exact prefix of them (in place, ``exact_prefix``).

    Returns the new population and costs (copies), how many trials were kept, and the
    first kept trial of least cost (``first_best``).
    """
    accept = f_trials < J[start:start + len(f_trials)] if strict else \
        f_trials <= J[start:start + len(f_trials)]
    kept = len(f_trials) if donors is None else exact_prefix(donors, start, accept)
    rows = slice(start, start + kept)
    P, J = P.copy(), J.copy()
    P[rows] = np.where(accept[:kept, None], U[:kept], P[rows])
    J[rows] = np.where(accept[:kept], f_trials[:kept], J[rows])
    return P, J, kept, first_best(f_trials[:kept])


ALGORITHM = Algorithm(name="de", label="DE", Params=Params, init=init, ask=ask, tell=tell)
