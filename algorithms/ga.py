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
    alpha = rng.uniform(-params.extra_range, 1.0 + params.extra_range, size=(nc // 2, dim))
    children = blend_crossover(state.X[parents[0::2]], state.X[parents[1::2]], alpha)
    # mutation: nm parents drawn uniformly, ceil(mu D) genes each get sigma_j N(0, 1)
    sigma = params.mutation_step * (state.upper - state.lower)
    mutants = gaussian_mutation(state.X[rng.integers(0, n, size=nm)],
                                int(np.ceil(params.mutation_rate * dim)), sigma, rng)
    offspring = np.concatenate([children, mutants])
    return state, clip_to_box(offspring, state.lower, state.upper)


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:  # sort the first population, WorstCost = its worst finite cost
        order = stable_order(fitness)
        return evolve(state, X=X[order], fitness=fitness[order], initialised=True,
                       worst=running_worst(-np.inf, fitness), best_x=X[order[0]],
                       best_f=float(fitness[order[0]]))
    # merge parents, children and mutants; stable sort; update WorstCost; truncate (YPEA101)
    X_all = np.concatenate([state.X, X])
    f_all = np.concatenate([state.fitness, fitness])
    keep = stable_order(f_all)[: state.X.shape[0]]
    return evolve(state, X=X_all[keep], fitness=f_all[keep],
                   worst=running_worst(state.worst, f_all), iteration=state.iteration + 1,
                   best_x=X_all[keep[0]], best_f=float(f_all[keep[0]]))


def offspring_counts(params: Params) -> tuple[int, int]:
    """(nc, nm) = (2 round(pc N / 2), round(pm N)), rounding halves away from zero (MATLAB)."""
    n = params.population_size
    return (2 * int(np.floor(params.crossover_fraction * n / 2 + 0.5)),
            int(np.floor(params.mutation_fraction * n + 0.5)))


def running_worst(worst: float, fitness: np.ndarray) -> float:
    """WorstCost = max(WorstCost, worst finite cost), the inf guard of docs/fidelity.md §G2."""
    finite = fitness[np.isfinite(fitness)]
    return max(worst, float(finite.max())) if finite.size else worst


def roulette_weights(fitness: np.ndarray, worst: float, pressure: float) -> np.ndarray:
    """P_i ~ exp(-beta J_i / J_worst), 0 for J_i = inf; uniform where no weight is positive."""
    finite = np.isfinite(fitness)
    weights = np.zeros(fitness.shape[0])
    if np.isfinite(worst) and worst > 0:
        weights[finite] = np.exp(-pressure * fitness[finite] / worst)
    if not weights.sum() > 0:  # no finite cost or J_worst <= 0: uniform over the finite ones
        weights = finite.astype(np.float64) if finite.any() else np.ones(fitness.shape[0])
    return weights / weights.sum()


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
    c = np.cumsum(roulette_weights(fitness, worst, params.selection_pressure))
    r = (1.0 - rng.random(count)) * c[-1]
    return np.minimum(np.searchsorted(c, r, side="left"), n - 1)


def blend_crossover(x1: np.ndarray, x2: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """Children alpha o x1 + (1 - alpha) o x2 and alpha o x2 + (1 - alpha) o x1, stacked."""
    return np.concatenate([alpha * x1 + (1.0 - alpha) * x2, alpha * x2 + (1.0 - alpha) * x1])


def gaussian_mutation(X: np.ndarray, genes: int, sigma: np.ndarray,
                      rng: np.random.Generator) -> np.ndarray:
    """Add sigma_j N(0, 1) to ``genes`` distinct coordinates j of every row (YPEA101 Mutate)."""
    m, dim = X.shape
    chosen = np.argsort(rng.random((m, dim)), axis=1)[:, :genes]  # randsample(nVar, nmu)
    step = np.zeros_like(X)
    rows = np.arange(m)[:, None]
    step[rows, chosen] = sigma[chosen] * rng.standard_normal((m, genes))
    return X + step


ALGORITHM = Algorithm(name="ga", label="GA", Params=Params, init=init, ask=ask, tell=tell)
