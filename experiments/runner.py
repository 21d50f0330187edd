"""The one ask -> evaluate -> tell loop, and the one evaluation counter.

After pymoo ``core/evaluator.py``: the algorithm never calls the objective; this module
does, counts every row it evaluates, and records the best-so-far after every iteration.
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from uavbench.algorithms.base import Algorithm
from uavbench.fused import fused_loop
from uavbench.problems.base import Problem

if TYPE_CHECKING:  # pandas is imported when a curve is first asked for (not in workers)
    import pandas as pd


@dataclass(frozen=True)
class Budget:
    """Stop after ``iterations`` iterations or ``evaluations`` function evaluations, first hit.

    Iterations are whole: a run under an evaluation budget stops at the end of the
    iteration that reaches the budget, so it may pass it by less than one iteration's worth
    (the curve records the evaluations at every iteration).
    """

    iterations: int | None = 150
    evaluations: int | None = None

    def __post_init__(self) -> None:
        for field in ("iterations", "evaluations"):
            value = getattr(self, field)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                      or value <= 0):
                raise ValueError(f"budget.{field}: expected a positive integer or null, "
                                 f"got {value!r}")
        if self.iterations is None and self.evaluations is None:
            raise ValueError("budget: set iterations, evaluations or both")


@dataclass(frozen=True)
class RunResult:
    best_x: np.ndarray
    best_f: float
    evaluations: int              # the algorithm's function evaluations
    evaluations_discarded: int    # rows evaluated speculatively and discarded unseen
    iterations: int
    wall_time: float              # seconds
    trace: dict[str, np.ndarray]  # the curve's columns: iteration, evaluations, best

    @cached_property
    def curve(self) -> pd.DataFrame:
        """The best-so-far after every iteration: columns iteration, evaluations, best.

        Made from ``trace`` when first asked for (a DataFrame costs some 0.7 ms a run
        inside the protocol, as much as 4 % of a 15 ms run; the store writes ``trace``
        without one)."""
        import pandas as pd

        return pd.DataFrame(self.trace)


@dataclass
class Counter:
    """Rows the problem evaluated: the one evaluation counter, and the contract's guard.

    The problem gets a copy of the candidates (a problem that writes into its input cannot
    change what the algorithm keeps), and its costs must be real numbers in (-inf, +inf],
    one per row: NaN, -inf, complex or non-numeric costs are refused, naming the problem.
    """

    computed: int = 0

    def evaluate(self, problem: Problem, X: np.ndarray) -> np.ndarray:
        raw = np.asarray(problem.evaluate(np.array(X, dtype=np.float64, copy=True)))
        return self.count(problem, raw, X.shape[0])

    def count(self, problem: Problem, raw: np.ndarray, rows: int,
              copy: bool = True) -> np.ndarray:
        """Check and count ``rows`` costs the problem computed (``evaluate`` or a fused loop).

        Returns them as a new float64 array; with ``copy=False`` float64 costs come back
        as they are (a fused loop's own array, not copied)."""
        raw = np.asarray(raw)
        if raw.dtype.kind not in "fiu" or raw.dtype == np.bool_:
            raise ValueError(f"problem {_name(problem)!r}: evaluate must return real costs, got "
                             f"dtype {raw.dtype}")
        f = raw.astype(np.float64, copy=copy)
        if f.shape != (rows,):
            raise ValueError(f"problem {_name(problem)!r}: evaluate returned shape {f.shape}, "
                             f"expected ({rows},)")
        if rows and not f.min() > -np.inf:  # one reduction: min is NaN if any cost is NaN
            raise ValueError(f"problem {_name(problem)!r}: evaluate returned NaN or -inf; costs "
                             f"must be in (-inf, +inf] (+inf marks an infeasible candidate)")
        self.computed += rows
        return f


HORIZON_FIELDS = {"iterations": "iterations", "max_evaluations": "evaluations"}


def with_horizon(params: Any, budget: Budget) -> Any:
    """The run's horizon handed to the optimizer, the one channel for every schedule.

    A ``Params`` dataclass field ``iterations`` or ``max_evaluations`` whose value is None is
    filled with the budget's ``iterations`` or ``evaluations`` (a value set by the user or
    the config is kept; a budget without one leaves None). L-SHADE's and jSO's population
    reduction, TPCSO's phases, ACVDEPSO's Cauchy scale and nevergrad's budget follow the
    run's budget through it, built-in or plug-in, however the run is built."""
    if not dataclasses.is_dataclass(params) or isinstance(params, type):
        return params
    names = {f.name for f in dataclasses.fields(params)}
    changes = {field: getattr(budget, source) for field, source in HORIZON_FIELDS.items()
               if field in names and getattr(params, field) is None
               and getattr(budget, source) is not None}
    return dataclasses.replace(params, **changes) if changes else params


def _name(problem: Problem) -> str:
    return getattr(problem, "name", type(problem).__name__)


def start(algorithm: Algorithm, params: Any, problem: Problem, rng: np.random.Generator,
          counter: Counter, max_redraws: int = 0) -> Any:
    """Initialise the algorithm and tell it its first population.

    With ``max_redraws > 0`` the whole initial population is drawn again (the algorithm's
    own ``init``), up to that many times, until one candidate has a finite cost; every
    redraw's evaluations are counted. This suite's protocol choice (docs/fidelity.md §P9), the
    same for every algorithm: ``initialisation.max_redraws`` in the config.
    """
    lower, upper = check_bounds(problem)
    state, X = algorithm.init(params, lower, upper, rng)
    fitness = counter.evaluate(problem, X)
    for _ in range(0 if np.isfinite(fitness).any() else max_redraws):
        state, X = algorithm.init(params, lower, upper, rng)
        fitness = counter.evaluate(problem, X)
        if np.isfinite(fitness).any():
            break
    return algorithm.tell(params, state, X, fitness)


def check_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The problem's box as two float64 (dim,) arrays, lower <= upper, finite."""
    name = getattr(problem, "name", type(problem).__name__)
    lower, upper = (np.asarray(b, dtype=np.float64) for b in problem.bounds)
    dim = int(problem.dim)
    if lower.shape != (dim,) or upper.shape != (dim,):
        raise ValueError(f"problem {name!r}: bounds have shapes {lower.shape} and {upper.shape}, "
                         f"expected ({dim},) for dim = {dim}")
    if not (np.isfinite(lower).all() and np.isfinite(upper).all() and (lower <= upper).all()):
        raise ValueError(f"problem {name!r}: bounds must be finite with lower <= upper")
    return lower, upper


def iterate(algorithm: Algorithm, params: Any, state: Any, problem: Problem,
            rng: np.random.Generator, counter: Counter) -> Any:
    """Ask, evaluate and tell until the algorithm completes one more iteration."""
    target = state.iteration + 1
    while state.iteration < target:
        state, X = algorithm.ask(params, state, rng)
        state = algorithm.tell(params, state, X, counter.evaluate(problem, X))
    return state


def run(algorithm: Algorithm, params: Any, problem: Problem, budget: Budget,
        rng: np.random.Generator, max_redraws: int = 0, fused: bool = True) -> RunResult:
    """One optimisation run; the best-so-far is recorded after every iteration.

    With ``fused=True`` the iterations go through the fused loop registered for this
    algorithm and the problem's kind (``uavbench.fused.FUSED``), where there is one: the
    same numbers as the generic ask -> evaluate -> tell loop, every cost it returns checked
    and counted here as ``evaluate``'s are. ``fused=False`` always takes the generic loop.
    """
    t0 = time.perf_counter()
    counter = Counter()
    params = with_horizon(params, budget)
    state = start(algorithm, params, problem, rng, counter, max_redraws)
    iterations, evaluations, bests = [0], [counter.computed - state.discarded], \
        [algorithm.best(state)[1]]
    loop = fused_loop(algorithm.name, problem) if fused else None
    while not _spent(budget, state.iteration, evaluations[-1]):
        left = _left(budget.iterations, state.iteration)
        done = None if loop is None else loop(
            params, state, rng, problem, FUSED_CHUNK if left is None else min(left, FUSED_CHUNK),
            _left(budget.evaluations, evaluations[-1]))
        if done is not None and len(done[2]):
            # several iterations in one compiled loop: every cost checked and counted here,
            # the curve's rows those the iterations one at a time would have recorded
            state, costs, rows, after = done
            counter.count(problem, costs, int(np.sum(rows)), copy=False)
            iterations.extend(range(state.iteration - len(rows) + 1, state.iteration + 1))
            evaluations.extend((evaluations[-1] + np.cumsum(rows)).tolist())
            bests.extend(np.asarray(after, dtype=np.float64).tolist())
            continue
        state = iterate(algorithm, params, state, problem, rng, counter)
        iterations.append(state.iteration)
        evaluations.append(counter.computed - state.discarded)
        bests.append(algorithm.best(state)[1])
    best_x, best_f = algorithm.best(state)
    trace = {"iteration": np.array(iterations, dtype=np.int64),
             "evaluations": np.array(evaluations, dtype=np.int64),
             "best": np.array(bests, dtype=np.float64)}
    return RunResult(best_x=np.asarray(best_x, dtype=np.float64).copy(), best_f=float(best_f),
                     evaluations=evaluations[-1], evaluations_discarded=int(state.discarded),
                     iterations=int(state.iteration), wall_time=time.perf_counter() - t0,
                     trace=trace)


def check_best(problem: Problem, best_x: np.ndarray, best_f: float) -> None:
    """The reported best must cost what it says (for a deterministic problem).

    One extra evaluation, not counted (the store calls it before it keeps a run): it checks
    the run, it is not part of the search.
    """
    if not getattr(problem, "deterministic", True):
        return
    x = np.asarray(best_x, dtype=np.float64)
    if x.shape != (int(problem.dim),):
        raise ValueError(f"run: best_x has shape {x.shape}, expected ({problem.dim},)")
    again = float(np.asarray(problem.evaluate(x[None, :].copy()), dtype=np.float64)[0])
    same = again == best_f or (np.isfinite(again) and np.isfinite(best_f)
                               and abs(again - best_f) <= 1e-9 * max(1.0, abs(best_f)))
    if not same:
        raise ValueError(f"run: the stored best_x costs {again!r}, not the reported best_f "
                         f"{best_f!r} (the algorithm's best and its cost disagree)")


FUSED_CHUNK = 256  # iterations per fused-loop call at most: its array of costs stays small


def _left(limit: int | None, used: int) -> int | None:
    return None if limit is None else limit - used


def _spent(budget: Budget, iteration: int, evaluations: int) -> bool:
    if budget.iterations is not None and iteration >= budget.iterations:
        return True
    return budget.evaluations is not None and evaluations >= budget.evaluations
