"""GA: real-coded genetic algorithm.

J. H. Holland, "Adaptation in Natural and Artificial Systems" (1975; MIT Press 1992), most
likely the FWL-PSO paper's baseline "GA [46]"; implemented as the Yarpiz YPEA101 real-coded
GA that the paper's code lineage is built on (docs/fidelity.md §G1): roulette mating
with P_i ~ exp(-beta J_i / J_worst), blend crossover with alpha ~ U(-gamma, 1 + gamma)^D,
Gaussian mutation of ceil(mu D) genes, and (mu + lambda) truncation of the merged
population. Per generation: nc = 2 round(pc N / 2) children and nm = round(pm N) mutants,
350 + 150 = 500 evaluations at N = 500, asked for in one batch.

Infinite costs (docs/fidelity.md §G2): J_worst is the running maximum of the *finite* costs seen,
an infinite cost has roulette weight 0, and with no positive weight (no finite cost, or
J_worst <= 0 where the ratio is undefined) the finite individuals, else all, are drawn
uniformly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavbench.algorithms.base import (
    Algorithm,
    StateBase,
    as_bounds,
    clip_to_box,
    evolve,
    stable_order,
    uniform_in_box,
)
from uavbench.checks import check_choice, check_positive_int, check_range


@dataclass(frozen=True)
class Params:
    population_size: int = 500            # nPop (FWL-PSO Table 1 N)
    crossover_fraction: float = 0.7       # pc: nc = 2 round(pc nPop / 2) children (YPEA101)
    extra_range: float = 0.4              # gamma: alpha ~ U(-gamma, 1 + gamma)^D (YPEA101)
    mutation_fraction: float = 0.3        # pm: nm = round(pm nPop) mutants (YPEA101)
    mutation_rate: float = 0.1            # mu: ceil(mu D) genes mutated per mutant (YPEA101)
    mutation_step: float = 0.1            # sigma = mutation_step (X_U - X_L) (YPEA101)
    selection: str = "roulette"           # YPEA101 options: "roulette" | "tournament" | "random"
    selection_pressure: float = 8.0       # beta of the roulette weights (YPEA101)
    tournament_size: int = 3              # m of YPEA101's TournamentSelection

    def __post_init__(self) -> None:
        check_positive_int("ga", "population_size", self.population_size, 2)
        check_range("ga", "crossover_fraction", self.crossover_fraction, 0.0, 10.0)
        check_range("ga", "extra_range", self.extra_range, 0.0, 10.0)
        check_range("ga", "mutation_fraction", self.mutation_fraction, 0.0, 10.0)
        check_range("ga", "mutation_rate", self.mutation_rate, 0.0, 1.0)
        check_range("ga", "mutation_step", self.mutation_step, 0.0, 10.0)
        check_choice("ga", "selection", self.selection, ("roulette", "tournament", "random"))
        check_range("ga", "selection_pressure", self.selection_pressure, 0.0, 1e3)
        check_positive_int("ga", "tournament_size", self.tournament_size, 1)
        if self.tournament_size > self.population_size:
            raise ValueError(f"ga.tournament_size: must be <= population_size "
                             f"({self.population_size}), got {self.tournament_size}")
        if offspring_counts(self) == (0, 0):
            raise ValueError("ga.crossover_fraction, ga.mutation_fraction: "
                             "at least one child or mutant per generation is needed")


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    X: np.ndarray                         # population (N, D), sorted by cost (stable)
    fitness: np.ndarray                   # its costs (N,), ascending
    worst: float                          # WorstCost: running max of the finite costs seen


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    X = uniform_in_box(rng, lower, upper, params.population_size)
    state = State(lower=lower, upper=upper, X=X, fitness=np.full(X.shape[0], np.inf), best_x=X[0],
                  worst=-np.inf)
    return state, X


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    nc, nm = offspring_counts(params)
    n, dim = state.X.shape
    # crossover: nc / 2 roulette-selected couples, two children each
    parents = select(params, state.fitness, state.worst, 2 * (nc // 2), rng)
    low, high = -params.extra_range, 1.0 + params.extra_range
    alpha = low + (high - low) * rng.random((nc // 2, dim))
    # mutation: nm parents drawn uniformly, ceil(mu D) genes each get sigma_j N(0, 1)
    mutant_of = rng.integers(0, n, size=nm)
    keys, normals = mutation_draws(rng, nm, dim, math.ceil(params.mutation_rate * dim))
    return state, offspring(state.X, parents, alpha, mutant_of, keys, normals,
                            params.mutation_step, state.lower, state.upper)


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:  # sort the first population, WorstCost = its worst finite cost
        order = stable_order(fitness)
        return evolve(state, X=X[order], fitness=fitness[order], initialised=True,
                       worst=running_worst(-np.inf, fitness), best_x=X[order[0]],
                       best_f=float(fitness[order[0]]))
    # merge parents, children and mutants; stable sort; update WorstCost; truncate (YPEA101)
    X_keep, f_keep, worst = truncate(state.X, state.fitness, X, fitness)
    return evolve(state, X=X_keep, fitness=f_keep, worst=max(state.worst, worst),
                   iteration=state.iteration + 1, best_x=X_keep[0], best_f=float(f_keep[0]))


def offspring_counts(params: Params) -> tuple[int, int]:
    """(nc, nm) = (2 round(pc N / 2), round(pm N)), rounding halves away from zero (MATLAB)."""
    n = params.population_size
    return (2 * math.floor(params.crossover_fraction * n / 2 + 0.5),
            math.floor(params.mutation_fraction * n + 0.5))


def running_worst(worst: float, fitness: np.ndarray) -> float:
    """WorstCost = max(WorstCost, worst finite cost), the inf guard of docs/fidelity.md §G2."""
    finite = fitness[np.isfinite(fitness)]
    return max(worst, float(finite.max())) if finite.size else worst


def roulette_weights(fitness: np.ndarray, worst: float, pressure: float) -> np.ndarray:
    """P_i ~ exp(-beta J_i / J_worst), 0 for J_i = inf; uniform where no weight is positive."""
    finite = np.isfinite(fitness)
    weights = np.zeros(fitness.shape[0])
    if math.isfinite(worst) and worst > 0:
        weights[finite] = exp_each(-pressure * fitness[finite] / worst)
    if not weights.sum() > 0:  # no finite cost or J_worst <= 0: uniform over the finite ones
        weights = finite.astype(np.float64) if finite.any() else np.ones(fitness.shape[0])
    return weights / weights.sum()


def exp_each(x: np.ndarray) -> np.ndarray:
    """exp of each item by the C library's ``exp`` (``math.exp``), inf where it overflows.

    Not ``np.exp``: numpy has a SIMD exp of its own where the CPU has AVX-512 and calls the
    C library's elsewhere, and the two need not agree to the last bit, which could move a
    roulette's pick from one machine to another."""
    values = x.tolist()
    try:
        return np.fromiter(map(math.exp, values), np.float64, len(values))
    except OverflowError:  # math.exp raises where C's exp returns inf
        return np.array([_exp_or_inf(v) for v in values])


def _exp_or_inf(v: float) -> float:
    try:
        return math.exp(v)
    except OverflowError:
        return math.inf


def select(params: Params, fitness: np.ndarray, worst: float, count: int,
           rng: np.random.Generator) -> np.ndarray:
    """``count`` parent indices by the configured YPEA101 selection."""
    n = fitness.shape[0]
    if params.selection == "random":
        return rng.integers(0, n, size=count)
    if params.selection == "tournament":  # best of m distinct, drawn uniformly (sorted pop.)
        keys = rng.random((count, n))
        return np.argpartition(keys, params.tournament_size - 1, axis=1)[
            :, : params.tournament_size].min(axis=1)
    # roulette wheel: the first i with cumsum(P)_i >= r, r ~ U(0, 1]
    P = roulette_weights(fitness, worst, params.selection_pressure)
    return roulette_parents(P, rng.random(count))


def roulette_parents(P: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The first i with cumsum(P)_i >= (1 - r) sum(P), r ~ U[0, 1) (so 1 - r in (0, 1])."""
    c = np.cumsum(P)
    return np.minimum(np.searchsorted(c, (1.0 - r) * c[-1], side="left"), P.shape[0] - 1)


def blend_crossover(x1: np.ndarray, x2: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Children alpha o x1 + (1 - alpha) o x2 and alpha o x2 + (1 - alpha) o x1, stacked."""
    return np.concatenate([alpha * x1 + (1.0 - alpha) * x2, alpha * x2 + (1.0 - alpha) * x1])


def gaussian_mutation(X: np.ndarray, genes: int, sigma: np.ndarray,
                      rng: np.random.Generator) -> np.ndarray:
    """Add sigma_j N(0, 1) to ``genes`` distinct coordinates j of every row (YPEA101 Mutate)."""
    keys, normals = mutation_draws(rng, X.shape[0], X.shape[1], genes)
    return mutate(X, keys, normals, sigma)


def mutation_draws(rng: np.random.Generator, m: int, dim: int,
                   genes: int) -> tuple[np.ndarray, np.ndarray]:
    """The mutation's randoms, in this order: sort keys (m, D), then N(0, 1) steps (m, genes)."""
    return rng.random((m, dim)), rng.standard_normal((m, genes))


def mutate(X: np.ndarray, keys: np.ndarray, normals: np.ndarray,
           sigma: np.ndarray) -> np.ndarray:
    """Row i plus sigma_j normals[i, g] at its g-th smallest key j (randsample(nVar, nmu))."""
    m, genes = normals.shape
    chosen = np.argsort(keys, axis=1)[:, :genes]
    step = np.zeros_like(X)
    step[np.arange(m)[:, None], chosen] = sigma[chosen] * normals
    return X + step


def offspring(X: np.ndarray, parents: np.ndarray, alpha: np.ndarray, mutant_of: np.ndarray,
              keys: np.ndarray, normals: np.ndarray, mutation_step: float,
              lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Children of the couples (parents[0::2], parents[1::2]) and mutants of X[mutant_of],
    stacked and clipped to the box (one YPEA101 generation)."""
    children = blend_crossover(X[parents[0::2]], X[parents[1::2]], alpha)
    sigma = mutation_step * (upper - lower)
    mutants = mutate(X[mutant_of], keys, normals, sigma)
    return clip_to_box(np.concatenate([children, mutants]), lower, upper)


def truncate(X: np.ndarray, fitness: np.ndarray, Y: np.ndarray,
             f_new: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The first N of the stable order of the merged (X | Y), and the merge's worst finite
    cost (-inf: none): (mu + lambda) truncation (YPEA101)."""
    X_all = np.concatenate([X, Y])
    f_all = np.concatenate([fitness, f_new])
    keep = stable_order(f_all)[: X.shape[0]]
    return X_all[keep], f_all[keep], running_worst(-np.inf, f_all)


ALGORITHM = Algorithm(name="ga", label="GA", Params=Params, init=init, ask=ask, tell=tell)
