"""The ask/tell Algorithm contract and the small array helpers every optimizer shares.

An algorithm is four pure functions over a frozen ``Params`` and a frozen ``State``
(docs/fidelity.md §A2, after evosax ``algorithms/base.py`` and optax ``_src/base.py``):

- ``init(params, lower, upper, rng) -> (state, X0)``: the first population to evaluate;
- ``ask(params, state, rng) -> (state, X)``: the next candidates;
- ``tell(params, state, X, fitness) -> state``: what they cost;
- ``best(state) -> (x, f)``: the best candidate seen so far.

``params`` is passed explicitly (as evosax does) so that a ``State`` holds arrays only.
The algorithm never calls the objective: the runner owns the loop and the evaluation
counter. Every ``State`` carries two counters the runner reads (all a plugin's State needs):

- ``iteration``: completed iterations (generations); 0 after the first ``tell``;
- ``discarded``: rows the algorithm was told but threw away unseen. Only the exact,
  speculative asynchronous updates (SPSO's global best, DE's in-place replacement) discard;
  the runner reports those rows apart from the algorithm's function evaluations.

The built-in optimizers' states extend ``StateBase``, which also holds what each of them
repeats: the box (``lower``, ``upper``), the best so far (``best_x``, ``best_f``, read by the
shared ``best``) and ``initialised`` (False until the first population has been told).
The initial population is drawn once per ``init``; redrawing it until a candidate is
feasible is the runner's one mechanism (``initialisation.max_redraws``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np


@dataclass(frozen=True, kw_only=True)
class Counters:
    """The two counters every algorithm state carries (the plugin contract)."""

    iteration: int = 0
    discarded: int = 0


@dataclass(frozen=True, kw_only=True)
class StateBase(Counters):
    """What every built-in state repeats: the box, the best so far, initialised."""

    lower: np.ndarray
    upper: np.ndarray
    best_x: np.ndarray
    best_f: float = np.inf
    initialised: bool = False             # False until the first population has been told


_FIELDS: dict[type, frozenset[str]] = {}


def evolve(state: Any, **changes: Any) -> Any:
    """``dataclasses.replace`` for a frozen state, without re-running ``__init__``.

    A shallow copy of ``state`` with ``changes``: the same object ``replace`` builds (the
    states define no ``__post_init__``), at a tenth of its cost, which matters in a loop of
    a few microseconds per iteration. An unknown field is refused, as ``replace`` does.
    """
    cls = type(state)
    names = _FIELDS.get(cls)
    if names is None:
        names = _FIELDS[cls] = frozenset(f.name for f in fields(cls))
    unknown = changes.keys() - names
    if unknown:
        raise TypeError(f"{cls.__name__}: no field(s) {sorted(unknown)}")
    new = object.__new__(cls)
    new.__dict__.update(state.__dict__)
    new.__dict__.update(changes)
    return new


def best(state: StateBase) -> tuple[np.ndarray, float]:
    """The best candidate so far and its cost."""
    return state.best_x, float(state.best_f)


@dataclass(frozen=True)
class Algorithm:
    """One registry entry: the four functions, the Params type and a display label."""

    name: str
    label: str
    Params: type
    init: Callable[..., tuple[Any, np.ndarray]]
    ask: Callable[..., tuple[Any, np.ndarray]]
    tell: Callable[..., Any]
    best: Callable[[Any], tuple[np.ndarray, float]] = best
    reconstructed: bool = False
    # optional: sweep(params, state, rng, row_kernel) -> (state, costs) | None, one whole
    # iteration priced through a problem's compiled one-row cost (the runner counts the costs)
    sweep: Callable[..., Any] | None = None
    # optional: sweeps(params, state, rng, row_kernel, iterations, evaluations) -> Sweeps |
    # None, ``sweep`` repeated in one compiled loop until either budget left is reached
    sweeps: Callable[..., Any] | None = None
    # optional: redraws(params, lower, upper, rng, row_kernel, attempts) -> (costs, X,
    # generator state after init) | None, the protocol's initial redraws in one compiled
    # loop (``box_redraws``): up to ``attempts`` populations drawn as ``init`` draws them and
    # priced through the problem's compiled cost until one is finite, rng left where
    # ``init`` draws the last (X)
    redraws: Callable[..., Any] | None = None


# what ``sweeps`` returns: (state, every cost in order, the rows priced in each iteration,
# the best cost after each iteration)
Sweeps = tuple[Any, np.ndarray, np.ndarray, np.ndarray]


def iterations_left(iterations: int | None, evaluations: int | None, rows: int) -> int:
    """For ``sweeps``: whole iterations of ``rows`` evaluations each until either budget left
    is reached (the iteration that reaches the evaluations ends the run, as the runner's)."""
    counts = [left for left in (iterations, None if evaluations is None
                                else -(-evaluations // rows)) if left is not None]
    return max(0, min(counts)) if counts else 0


# ---- array helpers shared by the PSO family and the evolutionary baselines ----------------


def uniform_in_box(rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray,
                   n: int) -> np.ndarray:
    """Eq. (7)/(8): 1_N (U - L) o R + 1_N L, with R ~ U[0, 1)^(n x D) (``rng.random``'s),
    as numpy computes ``lower + (upper - lower) * R`` (``uniform.uniform_box``: one pass)."""
    from uavbench.algorithms.uniform import uniform_box  # numba loads on first use

    return uniform_box(rng, lower, upper, n)


def population_draws(params: Any, dim: int) -> tuple[int, int, int]:
    """For ``box_redraws``: ``init`` draws ``params.population_size`` positions, nothing
    else."""
    return params.population_size, 0, 0


def box_redraws(draws: Callable[[Any, int], tuple[int, int, int]]) -> Callable[..., Any]:
    """The ``redraws`` of an algorithm whose ``init`` draws ``uniform_in_box(rng, lower,
    upper, n)``, then ``after`` more 64-bit outputs (uniform doubles), then
    ``uniform.permutation(rng, shuffled)`` (0: none), and nothing else: ``(n, after,
    shuffled) = draws(params, D)``. It runs ``redraw_kernel.box_redraws`` on the
    generator's words; None (the runner redraws through ``init`` and ``evaluate``) for
    another kernel than the terrain problem's, another generator than PCG64 or a population
    holding NaN or inf (the generator then as it was). Returns
    (every cost priced, the last population, the generator's ``state`` once ``init`` has
    drawn it): the runner checks that ``init`` draws that population and stops there."""

    def redraws(params: Any, lower: np.ndarray, upper: np.ndarray, rng: np.random.Generator,
                row_kernel: tuple[str, tuple], attempts: int) -> tuple | None:
        from uavbench.algorithms import redraw_kernel  # numba loads on first use
        from uavbench.algorithms.uniform import stream

        name, args = row_kernel
        found = stream(rng)
        if name != "terrain" or found is None:
            return None
        n, after, shuffled = draws(params, lower.shape[0])
        costs, X, end, end_buffer, priced = redraw_kernel.box_redraws(
            *found, np.ascontiguousarray(lower, dtype=np.float64),
            np.ascontiguousarray(upper, dtype=np.float64), int(n), int(after), int(shuffled),
            int(attempts), args)
        if not priced:
            return None
        # numpy's state dict: the (lo, hi) words of its 128-bit state and increment, the buffer
        state = {**rng.bit_generator.state, "has_uint32": int(end_buffer[0]),
                 "uinteger": int(end_buffer[1])}
        state["state"] = {"state": (int(end[1]) << 64) | int(end[0]),
                          "inc": (int(end[3]) << 64) | int(end[2])}
        return costs, X, state

    return redraws


def clip_to_box(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Eqs. (16c)/(18c): the masked bound replacement is exactly an elementwise clip."""
    return np.minimum(np.maximum(X, lower), upper)


def stable_order(fitness: np.ndarray) -> np.ndarray:
    """Eq. (11a), docs/fidelity.md §F10: a stable ascending sort; ties (all-inf too) keep order."""
    return np.argsort(fitness, kind="stable")


def first_best(fitness: np.ndarray) -> int:
    """stable_order(fitness)[0] without the sort: the first row of least cost (costs hold no
    NaN, the runner refuses it), all-inf giving row 0 as the stable order does."""
    return int(np.argmin(fitness))


def improve_personal_best(Xp: np.ndarray, Jp: np.ndarray, X: np.ndarray,
                          J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eq. (19): replace a personal best only on strict improvement, L_J = (J_X < J_p).

    New arrays, compiled (``pso_kernel.improve_kernel``): a selection, so exactly
    ``improve_personal_best_reference``'s arrays (tested).
    """
    from uavbench.algorithms.pso_kernel import improve_kernel  # numba loads on first use

    return improve_kernel(np.asarray(Xp, dtype=np.float64), np.asarray(Jp, dtype=np.float64),
                          np.asarray(X, dtype=np.float64), np.asarray(J, dtype=np.float64))


def improve_personal_best_reference(Xp: np.ndarray, Jp: np.ndarray, X: np.ndarray,
                                    J: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The readable eq. (19), in numpy."""
    mask = J < Jp
    return np.where(mask[:, None], X, Xp), np.where(mask, J, Jp)


def as_bounds(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    if lower.shape != upper.shape or lower.ndim != 1 or np.any(lower > upper):
        raise ValueError("bounds: lower and upper must be 1-D arrays of one shape, "
                         "with lower <= upper")
    return lower, upper


def absorbing_sweep(ask: Callable[..., Any], absorbed: Callable[..., Any], moved: str,
                    owner: str) -> Callable[..., Any]:
    """The ``sweep`` of an algorithm whose ``ask`` moves the rows ``state.<moved>`` and whose
    ``tell`` absorbs them (LL-PSO, TPCSO): ``ask``, then the moved rows priced by the terrain
    problem's compiled cost and absorbed in one pass (``swarm_kernel.price_absorb``), then
    the rest of ``tell`` (``absorbed(params, state, X, fitness, P, J)``). None (the runner
    asks and tells) before the first ``tell`` or for another kernel; the runner counts and
    checks the costs it returns."""
    def sweep(params: Any, state: Any, rng: np.random.Generator,
              row_kernel: tuple[str, tuple]) -> tuple[Any, np.ndarray] | None:
        name, args = row_kernel
        if name != "terrain" or not state.initialised:
            return None
        from uavbench.algorithms.swarm_kernel import price_absorb  # numba loads only here

        state, X = ask(params, state, rng)
        P, J, fitness, finite = price_absorb(state.X, state.fitness, getattr(state, moved), X,
                                             args)
        if not finite:
            raise ValueError(f"{owner} sweep: the moved rows hold non-finite values (NaN or inf)")
        return absorbed(params, state, X, fitness, P, J), fitness
    return sweep

