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

The runner bounds whatever an algorithm does (``experiments.runner``): every population is
a finite (n, dim) float array inside the box (else the run is refused, or clipped with
``out_of_bounds="clip"``), an iteration ends within a bounded number of rows, and
``best`` reports a told candidate. A schedule learns the run's horizon through ``Params``
fields ``iterations`` and ``max_evaluations`` defaulting to None, which the runner fills
from the budget (``experiments.runner.with_horizon``); ``uavbench.testing`` lists every rule.

The built-in optimizers' states extend ``StateBase``, which also holds what each of them
repeats: the box (``lower``, ``upper``), the best so far (``best_x``, ``best_f``, read by the
shared ``best``) and ``initialised`` (False until the first population has been told).
The initial population is drawn once per ``init``; redrawing it until a candidate is
feasible is the runner's one mechanism (``initialisation.max_redraws``).

Every optimizer here is plain numpy over the whole population: the readable reference. The
PSO family's array work also runs compiled where kernels are on (``swarm_kernels``), giving
the numpy lines' numbers.
An algorithm never imports a problem (tests/test_layout.py checks it).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from types import ModuleType
from typing import Any

import numpy as np

from uavbench.numerics import draws_agree, kernels_enabled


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
    """One registry entry: the four functions, the Params type and a display label.

    Nothing here knows a problem: an optimizer's whole run compiled together with a
    problem kind's cost is the runner's business (``uavbench.fused``), never the
    algorithm's."""

    name: str
    label: str
    Params: type
    init: Callable[..., tuple[Any, np.ndarray]]
    ask: Callable[..., tuple[Any, np.ndarray]]
    tell: Callable[..., Any]
    best: Callable[[Any], tuple[np.ndarray, float]] = best
    reconstructed: bool = False


# ---- array helpers shared by the PSO family and the evolutionary baselines ----------------


def uniform_in_box(rng: np.random.Generator, lower: np.ndarray, upper: np.ndarray,
                   n: int) -> np.ndarray:
    """Eq. (7)/(8): 1_N (U - L) o R + 1_N L, with R ~ U[0, 1)^(n x D) (``rng.random``'s)."""
    return lower + (upper - lower) * rng.random((n, lower.shape[0]))


def derived_horizon(owner: str, schedule: str, iterations: int | None,
                    max_evaluations: int | None, first: int, per_iteration: int) -> int:
    """A schedule's T_m: ``iterations``, else the iterations an evaluation budget allows
    after a first population of ``first`` rows, ceil((max_evaluations - first) /
    per_iteration). The runner fills both from the run's budget where they are None
    (``experiments.runner.with_horizon``); neither known is refused, naming the fields."""
    if iterations is not None:
        return iterations
    if max_evaluations is None:
        raise ValueError(f"{owner}.iterations / {owner}.max_evaluations: the {schedule} needs "
                         "a horizon; run through the runner (it fills them from the budget) "
                         "or set one, got both null")
    return max(1, -(-(max_evaluations - first) // per_iteration))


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
    """Eq. (19): replace a personal best only on strict improvement, L_J = (J_X < J_p)."""
    mask = J < Jp
    return np.where(mask[:, None], X, Xp), np.where(mask, J, Jp)


def swarm_kernels(draws: bool = False) -> ModuleType | None:
    """``algorithms.swarm_kernel`` (the PSO family's array work compiled, the same numbers)
    unless ``UAVBENCH_KERNELS`` is off or, for kernels that draw (``draws``), numba's draws
    are not numpy's here (``draws_agree``); None then (numpy's lines run). numba loads on
    the first call that finds kernels on."""
    if not kernels_enabled() or (draws and not draws_agree()):
        return None
    from uavbench.algorithms import swarm_kernel

    return swarm_kernel


def as_bounds(lower: np.ndarray, upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    lower = np.asarray(lower, dtype=np.float64)
    upper = np.asarray(upper, dtype=np.float64)
    if lower.shape != upper.shape or lower.ndim != 1 or np.any(lower > upper):
        raise ValueError("bounds: lower and upper must be 1-D arrays of one shape, "
                         "with lower <= upper")
    return lower, upper
