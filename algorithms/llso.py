"""LL-PSO: the level-based learning swarm optimizer (LLSO) with dynamic level numbers.

Q. Yang, W.-N. Chen, J. D. Deng, Y. Li, T. Gu, J. Zhang, "A level-based learning swarm
optimizer for large-scale optimization", IEEE Trans. Evolutionary Computation 22(4) (2018)
578-594; the FWL-PSO paper's baseline "LL-PSO [24]" (docs/fidelity.md §L1-§L7).

Per generation: draw the level number NL from the pool S by roulette on exp(7 r_k); sort the
swarm (stable) into NL levels of LS = floor(N / NL) particles, the remainder in the last
level; a particle of level l >= 3 learns from one particle of each of two distinct better
levels a < b, a particle of level 2 from two distinct particles of level 1 (the better one
first); level 1 passes unchanged and is not re-evaluated (N - LS evaluations). Every
exemplar sits in a better level, updated later or never, so all particles learn from the
positions at the start of the generation: the levels are moved in one block in the order
NL..2 and evaluated in one batch, which equals the sequential code (docs/fidelity.md §L3).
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
    first_best,
    stable_order,
    swarm_kernels,
    uniform_in_box,
)
from uavbench.checks import check_bool, check_positive_int, check_range


@dataclass(frozen=True)
class Params:
    population_size: int = 500            # NP (LLSO and FWL-PSO Table 1 N)
    level_pool: tuple[int, ...] = (4, 6, 8, 10, 20, 50)  # S, the level pool (docs/fidelity.md §L1)
    phi: float = 0.4                      # phi, second exemplar's weight (docs/fidelity.md §L1)
    selection_pressure: float = 7.0       # p_k ~ exp(7 r_k) (docs/fidelity.md §L2)
    harmonised: bool = False              # w_t on the r1 o v term (docs/fidelity.md §L5)
    inertia: float = 1.0                  # c0 = w_1 of the harmonised option (Table 1)
    inertia_damping: float = 0.98         # omega_damp of the harmonised option (Table 1)

    def __post_init__(self) -> None:
        check_positive_int("llso", "population_size", self.population_size, 4)
        pool = self.level_pool
        if isinstance(pool, str | int) or len(pool) == 0:
            raise ValueError(f"llso.level_pool: expected a non-empty list of integers >= 2, "
                             f"got {pool!r}")
        for value in pool:
            check_positive_int("llso", "level_pool", value, 2)
        object.__setattr__(self, "level_pool", tuple(int(v) for v in pool))
        if self.population_size // max(self.level_pool) < 2:
            raise ValueError(f"llso.level_pool: population_size // max(level_pool) must be >= 2 "
                             f"(level 2 learns from two level-1 particles), got "
                             f"{self.population_size} // {max(self.level_pool)}")
        check_range("llso", "phi", self.phi, 0.0, 10.0)
        check_range("llso", "selection_pressure", self.selection_pressure, 0.0, 100.0)
        check_bool("llso", "harmonised", self.harmonised)
        check_range("llso", "inertia", self.inertia, 0.0, 10.0)
        check_range("llso", "inertia_damping", self.inertia_damping, 0.0, 1.0)


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    X: np.ndarray                         # positions (NP, D)
    V: np.ndarray                         # velocities (NP, D), 0 at the start (C++ lineage)
    fitness: np.ndarray                   # current costs (NP,)
    records: np.ndarray                   # r_k per pool entry, initially 1 (docs/fidelity.md §L1)
    w: float = 1.0                        # inertia weight (harmonised option only)
    levels: int = 0                       # NL of the last generation
    choice: int = -1                      # pool index k of the pending generation
    rows: np.ndarray | None = None        # particles asked for (levels NL..2)
    pending_V: np.ndarray | None = None   # every particle's velocity after the generation


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    X = uniform_in_box(rng, lower, upper, params.population_size)
    state = State(lower=lower, upper=upper, X=X, V=np.zeros_like(X),
                  fitness=np.full(X.shape[0], np.inf), best_x=X[0], best_f=np.inf,
                  records=np.ones(len(params.level_pool)), w=params.inertia)
    return state, X


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    # choose NL by roulette on exp(7 r_k) (docs/fidelity.md §L2, step 1)
    k = roulette(level_probabilities(state.records, params.selection_pressure), rng)
    nl = params.level_pool[k]
    # partition: stable ascending sort, levels of LS ranks, the remainder in L_NL (step 2)
    order = stable_order(state.fitness)
    members, v, x = learn(params, state, order, nl, rng)
    state = evolve(state, choice=k, levels=nl, rows=members, pending_V=v)
    return state, x


def learn(params: Params, state: State, order: np.ndarray, nl: int,
          rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Levels NL..2 learn in one vectorised block (steps 3-4): (members, every particle's
    velocity after the generation, the members' new positions); level 1 keeps its
    velocity."""
    size = level_bounds(state.X.shape[0], nl)[1]  # LS
    w = state.w if params.harmonised else 1.0
    # every exemplar comes from a higher level's start-of-generation position, so the
    # blocks' order cannot change the result
    members = order[size:]
    kernel = swarm_kernels(draws=True)
    if kernel is not None:  # the draws and the update below, compiled: the same numbers
        V, x = state.V.copy(), np.empty((members.shape[0], state.X.shape[1]))
        kernel.level_learn_into(state.X, V, order, size, nl, float(w), float(params.phi),
                                state.lower, state.upper, rng, x)
        return members, V, x
    levels = np.minimum(np.arange(size, order.shape[0]) // size, nl - 1) + 1
    k1, k2 = exemplar_ranks(levels, members.shape[0], size, rng)
    # r1, r2, r3 ~ U[0, 1)^(m x D) in one call: the numbers of three calls in turn
    R1, R2, R3 = rng.random((3, members.shape[0], state.X.shape[1]))
    x, v = state.X[members], state.V[members]
    # v <- r1 o v + r2 o (x_k1 - x) + phi r3 o (x_k2 - x); x <- x + v; clip (docs/fidelity.md §L2)
    v = w * R1 * v + R2 * (state.X[order[k1]] - x) + params.phi * R3 * (state.X[order[k2]] - x)
    V = state.V.copy()
    V[members] = v
    return members, V, clip_to_box(x + v, state.lower, state.upper)


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:
        first = stable_order(fitness)[0]
        return evolve(state, X=X, fitness=fitness, best_x=X[first],
                       best_f=float(fitness[first]), initialised=True)
    # the learners' new positions and costs (their velocities: pending_V); level 1 unchanged
    P, J = state.X.copy(), state.fitness.copy()
    P[state.rows], J[state.rows] = X, fitness
    # best-so-far after every evaluation (strict "<"; docs/fidelity.md §L7)
    previous = state.best_f
    first = first_best(fitness)
    best_x, best_f = (X[first], float(fitness[first])) if fitness[first] < previous \
        else (state.best_x, previous)
    # record update for the chosen k only (docs/fidelity.md §L2 step 5, §L6)
    records = state.records.copy()
    records[state.choice] = relative_improvement(previous, best_f)
    return evolve(state, X=P, V=state.pending_V, fitness=J, best_x=best_x, best_f=best_f,
                   records=records, rows=None, pending_V=None, choice=-1,
                   iteration=state.iteration + 1,
                   w=state.w * params.inertia_damping)


def level_bounds(n: int, nl: int) -> np.ndarray:
    """Rank boundaries of the NL levels: LS = floor(n / NL) each, the last one takes the rest."""
    size = n // nl
    return np.append(np.arange(nl) * size, n)


def exemplar_ranks(level: int | np.ndarray, m: int, size: int,
                   rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Ranks of the two exemplars of ``m`` particles at ``level`` (1-based; one per particle
    or one for all), the better one first (docs/fidelity.md §L2, step 3)."""
    level = np.broadcast_to(np.asarray(level), (m,))
    # level 2: two distinct particles of L_1, the lower-cost (lower-rank) one as k1
    q1 = rng.integers(0, size, size=m)
    q2 = rng.integers(0, size - 1, size=m)
    q2 = q2 + (q2 >= q1)
    # level >= 3: two distinct levels a < b of 1..level-1, then one of the LS members of each
    l1 = rng.integers(0, np.maximum(level - 1, 1))
    l2 = rng.integers(0, np.maximum(level - 2, 1))
    l2 = l2 + (l2 >= l1)
    a, b = np.minimum(l1, l2), np.maximum(l1, l2)
    m1, m2 = rng.integers(0, size, size=m), rng.integers(0, size, size=m)
    two = level == 2
    return (np.where(two, np.minimum(q1, q2), a * size + m1),
            np.where(two, np.maximum(q1, q2), b * size + m2))


def level_probabilities(records: np.ndarray, pressure: float) -> np.ndarray:
    """p_k = exp(7 r_k) / sum_j exp(7 r_j), shifted by max r so exp cannot overflow.

    The C library's exp of each item (``math.exp``), not ``np.exp``: numpy's SIMD exp (where
    the CPU has AVX-512) need not agree with it to the last bit, which could move the
    roulette's pick from one machine to another."""
    z = np.array([math.exp(v) for v in (pressure * (records - records.max())).tolist()])
    return z / z.sum()


def roulette(p: np.ndarray, rng: np.random.Generator) -> int:
    """Index of the first cumulative probability >= r, r ~ U(0, 1]."""
    c = np.cumsum(p)
    return int(min(np.searchsorted(c, (1.0 - rng.random()) * c[-1]), p.shape[0] - 1))


def relative_improvement(previous: float, current: float) -> float:
    """r_k = |F_prev - f*| / |F_prev|, the C++ 1e-100 rule, the inf rules (docs/fidelity.md §L6)."""
    if not np.isfinite(previous):
        return 1.0 if np.isfinite(current) else 0.0
    if abs(previous) < 1e-100:
        return 1.0
    return abs(previous - current) / abs(previous)


ALGORITHM = Algorithm(name="llso", label="LL-PSO", Params=Params, init=init, ask=ask, tell=tell)
