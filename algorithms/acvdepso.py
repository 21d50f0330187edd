"""ACVDEPSO (reconstructed): a hybrid of PSO and DE with an adaptive Cauchy step on the best.

Z. Yu, Z. Si, X. Li, D. Wang, H. Song, "A novel hybrid particle swarm optimization algorithm
for path planning of UAVs", IEEE Internet of Things Journal 9(22) (2022) 22547-22558; most
likely the FWL-PSO paper's baseline "ACVDEPSO [47]" (docs/fidelity.md §H1).

RECONSTRUCTED: neither the paper's full text nor any code was at hand; this is this suite's
placeholder design (docs/fidelity.md §H2). Odd iterations move the swarm by the canonical PSO
of ``algorithms/pso.py`` (eqs. 15-19, attractor g); even iterations run DE/rand/1/bin on the
personal-best archive (F = 0.5, CR = 0.9, strict "<"; an accepted trial also becomes the
particle's position). Every iteration then perturbs g by a Cauchy step of scale
lambda_t = lambda_0 (1 - t / T) and keeps it if strictly better: N + 1 evaluations per
iteration, in two ask/tell pairs (the population move, then the 1-row Cauchy step).
g is the best-so-far over every evaluation, the personal bests' and the Cauchy steps'.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavbench.algorithms import pso
from uavbench.algorithms.base import (
    Algorithm,
    StateBase,
    as_bounds,
    clip_to_box,
    derived_horizon,
    evolve,
    first_best,
    improve_personal_best,
    uniform_in_box,
)
from uavbench.algorithms.de import binomial_mask, distinct_others, trial_vectors
from uavbench.checks import check_positive_int, check_range


@dataclass(frozen=True)
class Params(pso.Params):
    de_scale: float = 0.5                 # F of the DE move (docs/fidelity.md §H3)
    de_crossover: float = 0.9             # CR of the DE move (docs/fidelity.md §H3)
    cauchy_scale: float = 0.1             # lambda_0 of lambda_t (docs/fidelity.md §H3)
    iterations: int | None = None         # T_m, the Cauchy schedule's horizon; None: the run's
    max_evaluations: int | None = None    # the evaluation budget T_m is derived from if unset

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.gbest_update != "synchronous":
            raise ValueError("acvdepso.gbest_update: only "
                             "'synchronous' / false are supported")
        check_positive_int("acvdepso", "population_size", self.population_size, 4)
        check_range("acvdepso", "de_scale", self.de_scale, 0.0, 2.0)
        check_range("acvdepso", "de_crossover", self.de_crossover, 0.0, 1.0)
        check_range("acvdepso", "cauchy_scale", self.cauchy_scale, 0.0, 10.0)
        for field in ("iterations", "max_evaluations"):
            if getattr(self, field) is not None:
                check_positive_int("acvdepso", field, getattr(self, field), 1)


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    vmax: np.ndarray                      # V_U; V_L = -V_U (docs/fidelity.md §F6)
    X: np.ndarray                         # positions (N, D)
    V: np.ndarray                         # velocities (N, D)
    Xp: np.ndarray                        # personal bests, the DE archive (N, D)
    Jp: np.ndarray                        # their costs (N,)
    w: float                              # inertia weight of the next PSO move
    cauchy_next: bool = False             # True between the population move and the Cauchy step
    pending_V: np.ndarray | None = None   # velocities of the rows last asked (PSO move)

    @property
    def attractor(self) -> np.ndarray:    # the social attractor of pso.move: g
        return self.best_x


def horizon(params: Params) -> int:
    """T_m: ``iterations``, else the iterations an evaluation budget allows after the first
    population, ceil((max_evaluations - N) / (N + 1)) (a population move and the Cauchy step
    each iteration; docs/fidelity.md §H2). The runner fills both from the run's budget where
    they are None."""
    n = params.population_size
    return derived_horizon("acvdepso", "Cauchy schedule", params.iterations,
                           params.max_evaluations, n, n + 1)


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    horizon(params)  # refused here, before any draw, when there is none
    n = params.population_size
    vmax = params.velocity_fraction * (upper - lower)
    # position and velocity initialisation, eqs. (7)-(8), as in algorithms/pso.py
    X = uniform_in_box(rng, lower, upper, n)
    V = uniform_in_box(rng, -vmax, vmax, n) if params.initial_velocity == "uniform" \
        else np.zeros_like(X)
    state = State(lower=lower, upper=upper, vmax=vmax, X=X, V=V, Xp=X, Jp=np.full(n, np.inf),
                  best_x=X[0], best_f=np.inf, w=params.inertia)
    return state, X


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    t = state.iteration + 1  # the iteration in progress, 1-based
    if state.cauchy_next:
        # adaptive Cauchy perturbation of g (docs/fidelity.md §H2):
        # g' = clip(g + lambda_t (X_U - X_L) o c)
        lam = params.cauchy_scale * max(0.0, 1.0 - t / horizon(params))
        c = rng.standard_cauchy(state.best_x.shape[0])
        return state, cauchy_step(state.best_x, lam, c, state.lower, state.upper)
    if t % 2 == 1:  # odd iteration: the canonical PSO move, eqs. (15)-(18)
        R1, R2 = rng.random((2, *state.X.shape))  # = two consecutive draws of X's shape
        V, X = pso.move(params, state, R1, R2, slice(None))
        return evolve(state, pending_V=V), X
    # even iteration: DE/rand/1/bin on the personal-best archive, clipped (docs/fidelity.md §H2)
    n, dim = state.Xp.shape
    donors = distinct_others(rng, n, 3)
    cross = binomial_mask(rng, n, dim, params.de_crossover)
    scale = np.broadcast_to(params.de_scale, (n, dim))
    return state, trial_vectors(state.Xp, slice(None), donors, scale, cross,
                                state.lower, state.upper)


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:  # personal bests start at the positions, eq. (10)
        return with_best(evolve(state, X=X, Xp=X, Jp=fitness, initialised=True))
    if state.cauchy_next:  # keep g' only if strictly better; the iteration ends here
        if fitness[0] < state.best_f:
            state = evolve(state, best_x=X[0], best_f=float(fitness[0]))
        return evolve(state, cauchy_next=False, iteration=state.iteration + 1,
                       w=state.w * params.inertia_damping)  # damping once per iteration
    pso_move = (state.iteration + 1) % 2 == 1
    # PSO: personal bests, eq. (19); DE: greedy strict "<", and an accepted trial is also
    # the particle's position
    X_new, Xp, Jp, first = improve(state.X, X, state.Xp, state.Jp, fitness, not pso_move)
    if pso_move:
        changes = {"X": X, "V": state.pending_V, "pending_V": None}
    else:
        changes = {"X": X_new}
    # g <- the best personal best if strictly better than g (eqs. 11a, 12; stable order)
    if Jp[first] < state.best_f:
        changes.update(best_x=Xp[first], best_f=float(Jp[first]))
    return evolve(state, Xp=Xp, Jp=Jp, cauchy_next=True, **changes)


def with_best(state: State) -> State:
    """g <- the best personal best if strictly better than g (eqs. 11a, 12; stable order)."""
    first = first_best(state.Jp)  # stable_order(J_p)[0]
    if state.Jp[first] < state.best_f:
        return evolve(state, best_x=state.Xp[first], best_f=float(state.Jp[first]))
    return state


def improve(X: np.ndarray, Y: np.ndarray, Xp: np.ndarray, Jp: np.ndarray, f: np.ndarray,
            move: bool) -> tuple[np.ndarray | None, np.ndarray, np.ndarray, int]:
    """Candidates Y priced f: personal bests on strict improvement (eq. 19); with ``move``
    the improved rows of the positions X follow (the DE move, else None). Returns the new
    (X, X_p, J_p) and the first row of least J_p (eqs. 11a, 12: ``stable_order(J_p)[0]``,
    found by ``first_best`` without the sort)."""
    accept = f < Jp
    Xp, Jp = improve_personal_best(Xp, Jp, Y, f)
    return (np.where(accept[:, None], Y, X) if move else None), Xp, Jp, first_best(Jp)


def cauchy_step(g: np.ndarray, scale: float, c: np.ndarray, lower: np.ndarray,
                upper: np.ndarray) -> np.ndarray:
    """g' = clip(g + lambda_t (X_U - X_L) o c) as one row (1, D) (docs/fidelity.md §H2)."""
    return clip_to_box(g + scale * (upper - lower) * c, lower, upper)[None, :]


ALGORITHM = Algorithm(name="acvdepso", label="ACVDEPSO (reconstructed)", Params=Params,
                      init=init, ask=ask, tell=tell, reconstructed=True)
