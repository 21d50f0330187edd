"""TPCSO (reconstructed): co-evolutionary competitive swarm optimizer with three phases.

C. Huang, X. Zhou, X. Ran, Y. Liu, W. Deng, W. Deng, "Co-evolutionary competitive swarm
optimizer with three-phase for large-scale complex optimization problem", Information
Sciences 619 (2023), doi 10.1016/j.ins.2022.11.019; the FWL-PSO paper's baseline "TPCSO [26]".

RECONSTRUCTED: the paper's full text was not at hand. The CSO base is exact (Cheng & Jin,
IEEE TCYB 45(2) 2015, docs/fidelity.md §T2); the three-phase rules are this suite's
reconstruction from the abstract (docs/fidelity.md §T3). The swarm is split at random into two
halves; in each half particles are paired at random, the loser of a pair learns from its
winner and a phase-dependent attractor a_k, winners pass unchanged, and only losers are
evaluated (N / 2 per generation). Phase 1 (t/T < tau1): a_k = the mean of half k; phase 2
(t/T < tau2): the "excellent particles of both halves" (``phase2_exemplar``); phase 3: the
global best.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavbench.algorithms.base import (
    Algorithm,
    StateBase,
    as_bounds,
    clip_to_box,
    derived_horizon,
    evolve,
    first_best,
    stable_order,
    swarm_kernels,
    uniform_in_box,
)
from uavbench.checks import check_bool, check_choice, check_positive_int, check_range


@dataclass(frozen=True)
class Params:
    population_size: int = 500            # N (FWL-PSO Table 1; docs/fidelity.md §T4)
    phi: float = 0.1                      # phi on the attractor, never 0 (docs/fidelity.md §T4)
    iterations: int | None = None         # T_m, the phases' horizon; None: the run's
    max_evaluations: int | None = None    # the evaluation budget T_m is derived from if unset
    tau1: float = 1 / 3                   # phase 1 -> 2 at t / T = tau1 (docs/fidelity.md §T4)
    tau2: float = 2 / 3                   # phase 2 -> 3 at t / T = tau2 (docs/fidelity.md §T4)
    phase2_exemplar: str = "mean_of_bests"  # docs/fidelity.md §T3; or other_best, top_q_mean
    top_q: int = 5                        # q of "top_q_mean": the mean of the q best of each half
    split: str = "fixed"                  # "fixed" | "resplit" (docs/fidelity.md §T3)
    harmonised: bool = False              # w_t on the r1 o v term (docs/fidelity.md §T5)
    inertia: float = 1.0                  # c0 = w_1 of the harmonised option (Table 1)
    inertia_damping: float = 0.98         # omega_damp of the harmonised option (Table 1)

    def __post_init__(self) -> None:
        check_positive_int("tpcso", "population_size", self.population_size, 4)
        check_range("tpcso", "phi", self.phi, 0.0, 10.0)
        for field in ("iterations", "max_evaluations"):
            if getattr(self, field) is not None:
                check_positive_int("tpcso", field, getattr(self, field), 1)
        check_range("tpcso", "tau1", self.tau1, 0.0, 1.0)
        check_range("tpcso", "tau2", self.tau2, 0.0, 1.0)
        if self.tau1 > self.tau2:
            raise ValueError(f"tpcso.tau1: must be <= tau2 ({self.tau2}), got {self.tau1}")
        check_choice("tpcso", "phase2_exemplar", self.phase2_exemplar,
                     ("mean_of_bests", "other_best", "top_q_mean"))
        check_positive_int("tpcso", "top_q", self.top_q, 1)
        if self.top_q > self.population_size // 2:
            raise ValueError(f"tpcso.top_q: must be <= population_size // 2 "
                             f"({self.population_size // 2}), got {self.top_q}")
        check_choice("tpcso", "split", self.split, ("fixed", "resplit"))
        check_bool("tpcso", "harmonised", self.harmonised)
        check_range("tpcso", "inertia", self.inertia, 0.0, 10.0)
        check_range("tpcso", "inertia_damping", self.inertia_damping, 0.0, 1.0)


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    X: np.ndarray                         # positions (N, D)
    V: np.ndarray                         # velocities (N, D), 0 at the start (CSO)
    fitness: np.ndarray                   # current costs (N,)
    halves: tuple[np.ndarray, np.ndarray]  # P1, P2: particle indices, ascending
    w: float = 1.0                        # inertia weight (harmonised option only)
    losers: np.ndarray | None = None      # particles asked for
    pending_V: np.ndarray | None = None   # every particle's velocity after the generation


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    horizon(params)  # refused here, before any draw, when there is none
    X = uniform_in_box(rng, lower, upper, params.population_size)
    state = State(lower=lower, upper=upper, X=X, V=np.zeros_like(X),
                  fitness=np.full(X.shape[0], np.inf), best_x=X[0], best_f=np.inf,
                  halves=random_halves(X.shape[0], rng), w=params.inertia)
    return state, X


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    if params.split == "resplit":
        state = evolve(state, halves=random_halves(state.X.shape[0], rng))
    attractors = phase_attractors(params, state, phase(params, state.iteration))
    lose, v, x = learn(params, state, attractors, rng)
    return evolve(state, losers=lose, pending_V=v), x


def learn(params: Params, state: State, attractors: np.ndarray,
          rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pair, compete and move the losers, each half vectorised over its pairs: (losers, every
    particle's velocity after the generation, the losers' new positions); winners keep
    their velocities."""
    win, lose, split = pairs(state, rng)
    w = state.w if params.harmonised else 1.0
    kernel = swarm_kernels(draws=True)
    if kernel is not None:  # the draws and the update below, compiled: the same numbers
        V, x = state.V.copy(), np.empty((lose.shape[0], state.X.shape[1]))
        kernel.pair_learn_into(state.X, V, win, lose, split,
                               np.ascontiguousarray(attractors, dtype=np.float64), float(w),
                               float(params.phi), state.lower, state.upper, rng, x)
        return lose, V, x
    # r1, r2, r3 ~ U[0, 1)^(m x D) in one call: the numbers of three calls in turn
    R1, R2, R3 = rng.random((3, lose.shape[0], state.X.shape[1]))
    # half 1's losers learn from a_1, half 2's from a_2
    A = np.concatenate([np.broadcast_to(attractors[k], (n_k, state.X.shape[1]))
                        for k, n_k in enumerate((split, lose.shape[0] - split))])
    x, v = state.X[lose], state.V[lose]
    # loser update (docs/fidelity.md §T2, §T3):
    # v <- r1 o v + r2 o (x_w - x_l) + phi r3 o (a_k - x_l)
    v = w * R1 * v + R2 * (state.X[win] - x) + params.phi * R3 * (A - x)
    V = state.V.copy()
    V[lose] = v
    # x_l <- x_l + v_l, clipped to the box
    return lose, V, clip_to_box(x + v, state.lower, state.upper)


def pairs(state: State, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, int]:
    """Each half's random pairs and their competition (``compete``, half 1 then half 2):
    (winners, losers, how many losers half 1 has)."""
    winners, losers = [], []
    for half in state.halves:
        w_k, l_k = compete(half, state.fitness, rng)
        winners.append(w_k)
        losers.append(l_k)
    return np.concatenate(winners), np.concatenate(losers), losers[0].shape[0]


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:
        first = stable_order(fitness)[0]
        return evolve(state, X=X, fitness=fitness, best_x=X[first],
                       best_f=float(fitness[first]), initialised=True)
    # the losers' new positions and costs (their velocities: pending_V); winners unchanged
    P, J = state.X.copy(), state.fitness.copy()
    P[state.losers], J[state.losers] = X, fitness
    # best-so-far (strict "<"); winners were not moved, so only the losers can improve it
    first = first_best(fitness)
    if fitness[first] < state.best_f:
        state = evolve(state, best_x=X[first], best_f=float(fitness[first]))
    return evolve(state, X=P, V=state.pending_V, fitness=J, losers=None, pending_V=None,
                   iteration=state.iteration + 1, w=state.w * params.inertia_damping)


def horizon(params: Params) -> int:
    """T_m: ``iterations``, else the generations an evaluation budget allows after the first
    population, ceil((max_evaluations - N) / (N / 2)) (N / 2 losers priced a generation;
    docs/fidelity.md §T4). The runner fills both from the run's budget where they are None."""
    n = params.population_size
    return derived_horizon("tpcso", "phase schedule", params.iterations,
                           params.max_evaluations, n, n // 2)


def phase(params: Params, completed: int) -> int:
    """Phase of the next generation, by progress tau = t / T_m (t completed generations)."""
    tau = completed / horizon(params)
    return 1 if tau < params.tau1 else (2 if tau < params.tau2 else 3)


def random_halves(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A random even split into P1 and P2 (N // 2 and the rest), indices ascending."""
    perm = rng.permutation(n)
    return np.sort(perm[: n // 2]), np.sort(perm[n // 2:])


def compete(members: np.ndarray, fitness: np.ndarray,
            rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Random pairs of ``members`` (one left out if odd); (winners, losers), CSO tie rule."""
    perm = rng.permutation(members)
    m = perm.shape[0] // 2
    first, second = perm[:m], perm[m: 2 * m]
    # CSO_original.m: the first is the loser only if its cost is strictly larger
    first_loses = fitness[first] > fitness[second]
    return np.where(first_loses, second, first), np.where(first_loses, first, second)


def phase_attractors(params: Params, state: State, current: int) -> np.ndarray:
    """a_k for the two halves (2, D), from the positions before any update (docs/fidelity.md
    §T3)."""
    X, f = state.X, state.fitness
    if current == 1:  # the mean of each half: CSO run in each half separately
        return np.stack([X[h].mean(axis=0) for h in state.halves])
    if current == 3:  # the global best
        return np.stack([state.best_x, state.best_x])
    ranked = [h[stable_order(f[h])] for h in state.halves]  # each half, best first
    if params.phase2_exemplar == "other_best":
        return np.stack([X[ranked[1][0]], X[ranked[0][0]]])
    q = 1 if params.phase2_exemplar == "mean_of_bests" else params.top_q
    a = X[np.concatenate([r[:q] for r in ranked])].mean(axis=0)
    return np.stack([a, a])


ALGORITHM = Algorithm(name="tpcso", label="TPCSO (reconstructed)", Params=Params, init=init,
                      ask=ask, tell=tell, reconstructed=True)
