"""Canonical inertia-weight global-best PSO.

Kennedy & Eberhart (1995), with the inertia weight of Shi & Eberhart (1998); in the FWL-PSO
paper (Nguyen, Kwok, Ha, ASOC 2024) the baseline "PSO [16]" of §4.1 / Table 2.

It uses exactly FWL-PSO's machinery (eqs. 7-19; docs/fidelity.md §C2), with
the social attractor set to the global best: PSO versus FWL-PSO is then a clean ablation of
the Fermat-Weber point. The SPSO code lineage's behaviours (zero initial velocity, velocity
mirroring, asynchronous global best, redrawing the swarm until one particle is feasible)
are fields of ``Params``; SPSO (``algorithms/spso.py``) is this update on the spherical
encoding with those fields switched on.

The asynchronous global best is exact and batched: a tail of the swarm is moved with the
current global best and evaluated; the rows up to and including the first one that
improves the global best are kept, the rest are discarded unseen (``State.discarded``)
and moved again with the new best. The result equals the reference's particle-by-particle
loop; the discarded rows cost wall time, not function evaluations.

Where the problem has a compiled one-row cost (the terrain problem's ``row_kernel()``) and
the run allows it (``run(..., row_kernels=True)``), ``sweep`` does the whole iteration in one
compiled particle loop instead (``algorithms/pso_kernel.py``): the same random draws and
float operations, so the same numbers, with no row discarded. The algorithm still never
calls the objective itself: the runner hands it the problem's kernel and checks and counts
every cost the sweep returns. Speculation stays the path for every other problem. In
synchronous mode (PSO, FWL-PSO) ``sweep`` moves, prices and updates the personal bests of
blocks of particles in one compiled pass (``pso_kernel.sync_terrain_sweep``), the same numbers.
``sweeps`` runs the iterations left in one compiled loop of those passes (the runner calls
it first: ``sync_terrain_run``, ``async_terrain_run``), the same numbers and curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavbench.algorithms.base import (
    Algorithm,
    StateBase,
    Sweeps,
    as_bounds,
    box_redraws,
    clip_to_box,
    evolve,
    first_best,
    improve_personal_best,
    iterations_left,
    uniform_in_box,
)
from uavbench.algorithms.uniform import stream, uniform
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
    rows = slice(state.cursor, None)
    V, X = move(params, state, state.R1[rows], state.R2[rows], rows)
    return evolve(state, pending_V=V), X


def draw_pair(rng: np.random.Generator, shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """R1 then R2 ~ U[0, 1)^shape (eq. 15) in one call: the same numbers as two calls, since
    ``Generator.random`` fills its output in order, one draw per element (``uniform``: the
    same numbers, faster)."""
    R = uniform(rng, (2, *shape))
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
    """One move of the particles in ``rows``: eqs. (15)-(18), compiled (one pass, no temporaries).

    ``pso_kernel.move_kernel``: the same numbers as ``move_reference`` (tested bit for bit).
    """
    from uavbench.algorithms.pso_kernel import move_kernel  # numba loads on the first move

    c = np.ascontiguousarray
    return move_kernel(c(state.X[rows]), c(state.V[rows]), c(state.Xp[rows]), c(R1), c(R2),
                       c(state.attractor, dtype=np.float64), float(state.w),
                       float(params.cognitive), float(params.social), c(state.vmax),
                       c(state.lower), c(state.upper), params.boundary == "mirror")


def move_reference(params: Params, state: State, R1: np.ndarray, R2: np.ndarray,
                   rows: slice) -> tuple[np.ndarray, np.ndarray]:
    """The readable numpy move of the particles in ``rows``: eqs. (15)-(18)."""
    X, V, Xp = state.X[rows], state.V[rows], state.Xp[rows]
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


def sweep(params: Params, state: State, rng: np.random.Generator,
          row_kernel: tuple[str, tuple]) -> tuple[State, np.ndarray] | None:
    """One whole iteration priced by a compiled cost, or None (the runner then asks and tells).

    The runner calls it (``run(..., row_kernels=True)``) with the problem's
    ``row_kernel()``, and counts and checks the N costs it returns. Asynchronous: the
    particle loop prices row by row (``pso_kernel.async_terrain_sweep``), nothing discarded.
    Synchronous: move, price and personal bests in one blocked pass
    (``pso_kernel.sync_terrain_sweep``). Both draw this iteration's randoms as ``ask`` does
    and give ``ask``/``tell``'s numbers (tested). None mid-iteration, before the first
    ``tell``, or for a kernel other than the terrain problem's ``("terrain", args)``.
    """
    name, args = row_kernel
    if name != "terrain" or not state.initialised or state.cursor != 0:
        return None
    if params.gbest_update == "synchronous":
        return _sync_sweep(params, state, rng, args)
    from uavbench.algorithms.pso_kernel import async_terrain_sweep  # numba loads only here

    # this iteration's randoms, drawn once and in ask's order
    R1, R2 = draw_pair(rng, state.X.shape)
    X, V, Xp, Jp = state.X.copy(), state.V.copy(), state.Xp.copy(), state.Jp.copy()
    attractor, fitness = state.attractor.copy(), np.empty(X.shape[0])
    best_f, improved = async_terrain_sweep(
        X, V, Xp, Jp, R1, R2, attractor, float(state.best_f), float(state.w),
        float(params.cognitive), float(params.social), state.vmax, state.lower, state.upper,
        params.boundary == "mirror", fitness, args)
    state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp)
    if improved >= 0:
        state = evolve(state, best_x=attractor, best_f=float(best_f), attractor=attractor)
    return _end_iteration(params, state), fitness


def _sync_sweep(params: Params, state: State, rng: np.random.Generator,
                args: tuple) -> tuple[State, np.ndarray]:
    from uavbench.algorithms.pso_kernel import sync_terrain_sweep  # numba loads only here

    # ask: this iteration's randoms and the move, eqs. (15)-(18); tell: eq. (19)
    R1, R2 = draw_pair(rng, state.X.shape)
    c = np.ascontiguousarray
    X, V, Xp, Jp, fitness, finite = sync_terrain_sweep(
        c(state.X), c(state.V), c(state.Xp), c(state.Jp), R1, R2,
        c(state.attractor, dtype=np.float64), float(state.w), float(params.cognitive),
        float(params.social), c(state.vmax), c(state.lower), c(state.upper),
        params.boundary == "mirror", args)
    if not finite:
        raise ValueError("pso sweep: the moved swarm holds non-finite values (NaN or inf)")
    # elite and global best, eqs. (11)-(12), then the inertia damping
    state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp, pending_V=None)
    return _end_iteration(params, _with_global_best(state)), fitness


def sweeps(params: Params, state: State, rng: np.random.Generator, row_kernel: tuple[str, tuple],
           iterations: int | None, evaluations: int | None) -> Sweeps | None:
    """``sweep`` repeated in one compiled loop (``pso_kernel.sync_terrain_run``,
    ``async_terrain_run``) until ``iterations`` more iterations are done or ``evaluations``
    more rows are priced (the iteration that reaches it ends): the same numbers, draws and
    state as that many ``sweep`` calls (tested), without a return to Python between them.
    None where ``sweep`` declines, or where the generator's words are not at hand
    (``uniform.stream``); the runner then sweeps one iteration at a time."""
    return _sweeps(params, state, rng, row_kernel, iterations, evaluations, None)


def _sweeps(params: Params, state: State, rng: np.random.Generator,
            row_kernel: tuple[str, tuple], iterations: int | None, evaluations: int | None,
            fwl: tuple | None) -> Sweeps | None:
    """``sweeps`` with FWL-PSO's attractor (``fwl``: ``pso_kernel.sync_terrain_run``'s tuple)
    or X_G (None)."""
    name, args = row_kernel
    n = state.X.shape[0]
    count, found = iterations_left(iterations, evaluations, n), stream(rng)
    if name != "terrain" or not state.initialised or state.cursor != 0 or count < 1 or \
            found is None:
        return None
    from uavbench.algorithms import pso_kernel  # numba loads only here

    words = found[0]
    c = np.ascontiguousarray
    common = (float(params.inertia_damping), float(params.cognitive), float(params.social),
              c(state.vmax), c(state.lower), c(state.upper), params.boundary == "mirror", args,
              words, count)
    if params.gbest_update == "synchronous":
        X, V, Xp, Jp, attractor, first, w, done, finite, costs, bests = \
            pso_kernel.sync_terrain_run(state.X.copy(), state.V.copy(), state.Xp.copy(),
                                        state.Jp.copy(), c(state.attractor, np.float64),
                                        float(state.w), *common,
                                        fwl or (0, False, 0, 0.0, False))
        if not finite:
            raise ValueError("pso sweep: the moved swarm holds non-finite values (NaN or inf)")
        state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp, best_x=Xp[first], best_f=float(Jp[first]),
                       attractor=attractor, w=w, iteration=state.iteration + done,
                       pending_V=None)
        return state, costs.reshape(-1), np.full(done, n, dtype=np.int64), bests
    X, V, Xp, Jp = state.X.copy(), state.V.copy(), state.Xp.copy(), state.Jp.copy()
    attractor = state.attractor.copy()
    best_f, w, costs, bests = pso_kernel.async_terrain_run(
        X, V, Xp, Jp, attractor, float(state.best_f), float(state.w), *common)
    # X_G and the attractor are one point in this mode (``_tell_asynchronous``)
    state = evolve(state, X=X, V=V, Xp=Xp, Jp=Jp, best_x=attractor, best_f=float(best_f),
                   attractor=attractor, w=w, iteration=state.iteration + count)
    return state, costs.reshape(-1), np.full(count, n, dtype=np.int64), bests


def _set_rows(A: np.ndarray, rows: slice, values: np.ndarray) -> np.ndarray:
    out = A.copy()
    out[rows] = values
    return out


def initial_draws(params: Params, dim: int) -> tuple[int, int, int]:
    """``init``'s draws for ``box_redraws``: N positions, then N D uniform velocities (eq. 8)
    or none (zero velocities)."""
    n = params.population_size
    return n, n * dim if params.initial_velocity == "uniform" else 0, 0


ALGORITHM = Algorithm(name="pso", label="PSO", Params=Params, init=init, ask=ask, tell=tell,
                      sweep=sweep, sweeps=sweeps, redraws=box_redraws(initial_draws))
