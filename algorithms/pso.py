"""Canonical inertia-weight global-best PSO.

Kennedy & Eberhart (1995), with the inertia weight of Shi & Eberhart (1998); in the FWL-PSO
paper (Nguyen, Kwok, Ha, ASOC 2024) the baseline "PSO [16]" of §4.1 / Table 2.

It uses exactly FWL-PSO's machinery (eqs. 7-19; docs/fidelity.md §C2), with
the social attractor set to the global best: PSO versus FWL-PSO is then a clean ablation of
the Fermat-Weber point. The SPSO code lineage's behaviours (zero initial velocity, velocity
mirroring, asynchronous global best, redrawing the swarm until one particle is feasible)
are fields of ``Params``; SPSO (``algorithms/spso.py``) is this update on the spherical
encoding with those fields switched on.

The asynchronous global best is exact. With ``batching: exact`` (the default) each particle
is asked alone, moved with the global best its predecessors left: every row asked is
counted. With ``batching: speculative`` (for cheap problems: fewer, larger asks) the tail of
the swarm is moved with the current global best and evaluated; the rows up to and including
the first one that improves the global best are kept, the rest are discarded unseen
(``State.discarded``) and moved again with the new best. Both equal the reference's
particle-by-particle loop.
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
    improve_personal_best,
    swarm_kernels,
    uniform_in_box,
)
from uavbench.checks import check_choice, check_positive_int, check_range


@dataclass(frozen=True)
class Params:
    population_size: int = 500            # N (Table 1)
    inertia: float = 1.0                  # c0, the initial inertia weight w_1 (Table 1)
    inertia_damping: float = 0.98         # omega_damp: w_{t+1} = omega_damp w_t (Table 1)
    cognitive: float = 1.5                # c1 (Table 1)
    social: float = 1.5                   # c2 (Table 1)
    velocity_fraction: float = 0.5        # alpha: V_U = alpha (X_U - X_L) (docs/fidelity.md §F6)
    initial_velocity: str = "uniform"     # eq. (8) "uniform" in [V_L, V_U]; SPSO code: "zero"
    boundary: str = "clip"                # eq. (18) "clip"; SPSO code: "mirror" (negate v, clip)
    gbest_update: str = "synchronous"     # eqs. (15)-(19) matrix form; SPSO code: "asynchronous"
    batching: str = "exact"               # asynchronous: "exact" (one a row) | "speculative"

    def __post_init__(self) -> None:
        owner = type(self).__module__.rsplit(".", 1)[-1]
        check_positive_int(owner, "population_size", self.population_size, 2)
        check_range(owner, "inertia", self.inertia, 0.0, 10.0)
        check_range(owner, "inertia_damping", self.inertia_damping, 0.0, 1.0)
        check_range(owner, "cognitive", self.cognitive, 0.0, 10.0)
        check_range(owner, "social", self.social, 0.0, 10.0)
        check_range(owner, "velocity_fraction", self.velocity_fraction, 0.0, 10.0)
        check_choice(owner, "initial_velocity", self.initial_velocity, ("uniform", "zero"))
        check_choice(owner, "boundary", self.boundary, ("clip", "mirror"))
        check_choice(owner, "gbest_update", self.gbest_update, ("synchronous", "asynchronous"))
        check_choice(owner, "batching", self.batching, ("exact", "speculative"))


@dataclass(frozen=True, kw_only=True)
class State(StateBase):
    vmax: np.ndarray                      # V_U; V_L = -V_U
    X: np.ndarray                         # positions (N, D)
    V: np.ndarray                         # velocities (N, D)
    Xp: np.ndarray                        # personal bests X_p (N, D)
    Jp: np.ndarray                        # their costs J_p (N,)
    attractor: np.ndarray                 # social attractor of eq. (15): X_G here, F in FWL-PSO
    w: float                              # inertia weight of the next move
    cursor: int = 0                       # asynchronous mode: first particle not yet moved
    R1: np.ndarray | None = None          # this iteration's random matrices (asynchronous mode)
    R2: np.ndarray | None = None
    pending_V: np.ndarray | None = None   # velocities of the rows last asked


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    lower, upper = as_bounds(lower, upper)
    n = params.population_size
    vmax = params.velocity_fraction * (upper - lower)
    # position initialisation, eq. (7)
    X = uniform_in_box(rng, lower, upper, n)
    # velocity initialisation, eq. (8) (or zeros, as the SPSO code does)
    uniform = params.initial_velocity == "uniform"
    V = uniform_in_box(rng, -vmax, vmax, n) if uniform else np.zeros_like(X)
    state = State(lower=lower, upper=upper, vmax=vmax, X=X, V=V, Xp=X, Jp=np.full(n, np.inf),
                  best_x=X[0], best_f=np.inf, attractor=X[0], w=params.inertia)
    return state, X


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    if params.gbest_update == "synchronous":
        R1, R2 = draw_pair(rng, state.X.shape)
        V, X = move(params, state, R1, R2, slice(None))
        return evolve(state, pending_V=V), X
    # asynchronous: draw this iteration's randoms once, then move the tail from the cursor
    if state.cursor == 0:
        R1, R2 = draw_pair(rng, state.X.shape)
        state = evolve(state, R1=R1, R2=R2)
    rows = slice(state.cursor, state.cursor + 1 if params.batching == "exact" else None)
    V, X = move(params, state, state.R1[rows], state.R2[rows], rows)
    return evolve(state, pending_V=V), X


def draw_pair(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """R1 then R2 ~ U[0, 1)^shape (eq. 15) in one call: the same numbers as two calls, since
    ``Generator.random`` fills its output in order, one draw per element."""
    R = rng.random((2, *shape))
    return R[0], R[1]


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    fitness = np.asarray(fitness, dtype=np.float64)
    if not state.initialised:
        return _tell_initial(params, state, X, fitness)
    if params.gbest_update == "synchronous":
        # personal bests, eq. (19); elite and global best, eqs. (11)-(12)
        Xp, Jp = improve_personal_best(state.Xp, state.Jp, X, fitness)
        state = evolve(state, X=X, V=state.pending_V, Xp=Xp, Jp=Jp, pending_V=None)
        return _end_iteration(params, _with_global_best(state))
    return _tell_asynchronous(params, state, X, fitness)


def move(params: Params, state: State, R1: np.ndarray, R2: np.ndarray,
         rows: slice) -> tuple[np.ndarray, np.ndarray]:
    """One move of the particles in ``rows``: eqs. (15)-(18); new (V, X) arrays (compiled
    where kernels are on: ``swarm_kernel.pso_move``, the same numbers)."""
    X, V, Xp = state.X[rows], state.V[rows], state.Xp[rows]
    kernel = swarm_kernels()
    if kernel is not None:
        return kernel.pso_move(X, V, Xp, R1, R2, state.attractor, float(state.w),
                               float(params.cognitive), float(params.social), state.vmax,
                               state.lower, state.upper, params.boundary == "mirror")
    # velocity update, eq. (15)
    V = (state.w * V + params.cognitive * R1 * (Xp - X)
         + params.social * R2 * (state.attractor - X))
    # velocity clamp, eq. (16)
    V = clip_to_box(V, -state.vmax, state.vmax)
    # position update, eq. (17)
    X = X + V
    # position bounds, eq. (18); "mirror" first negates the velocity of escaping coordinates
    if params.boundary == "mirror":
        out = (X < state.lower) | (X > state.upper)
        V = np.where(out, -V, V)
    return V, clip_to_box(X, state.lower, state.upper)


def _tell_initial(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    # personal bests start at the positions, eq. (10)
    state = evolve(state, X=X, Xp=X, Jp=fitness)
    return _with_global_best(evolve(state, initialised=True))


def _with_global_best(state: State) -> State:
    # eqs. (11a), (12): X_G and J_G are the first row of the stably sorted personal bests
    first = first_best(state.Jp)
    return evolve(state, best_x=state.Xp[first], best_f=float(state.Jp[first]),
                   attractor=state.Xp[first])


def _end_iteration(params: Params, state: State) -> State:
    # inertia damping once per iteration: w_t = c0 omega_damp^(t-1) (docs/fidelity.md §F11)
    return evolve(state, w=state.w * params.inertia_damping, iteration=state.iteration + 1,
                   cursor=0, R1=None, R2=None, pending_V=None)


def _tell_asynchronous(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    start = state.cursor
    # the first moved particle that beats the global best ends the batch (strict "<")
    beats = np.flatnonzero(fitness < state.best_f)
    kept = len(fitness) if beats.size == 0 else int(beats[0]) + 1
    rows = slice(start, start + kept)
    Xp, Jp = improve_personal_best(state.Xp[rows], state.Jp[rows], X[:kept], fitness[:kept])
    state = evolve(
        state,
        X=_set_rows(state.X, rows, X[:kept]),
        V=_set_rows(state.V, rows, state.pending_V[:kept]),
        Xp=_set_rows(state.Xp, rows, Xp),
        Jp=_set_rows(state.Jp, rows, Jp),
        cursor=start + kept,
        discarded=state.discarded + len(fitness) - kept,
        pending_V=None,
    )
    if beats.size:
        j = start + kept - 1
        state = evolve(state, best_x=state.Xp[j], best_f=float(state.Jp[j]), attractor=state.Xp[j])
    if state.cursor == state.X.shape[0]:
        return _end_iteration(params, state)
    return state


def _set_rows(A: np.ndarray, rows: slice, values: np.ndarray) -> np.ndarray:
    out = A.copy()
    out[rows] = values
    return out


ALGORITHM = Algorithm(name="pso", label="PSO", Params=Params, init=init, ask=ask, tell=tell)
