"""The one ask -> evaluate -> tell loop, the one evaluation counter, and the run's bounds.

After pymoo ``core/evaluator.py``: the algorithm never calls the objective; this module
does, counts every row it evaluates, and records the best-so-far after every iteration.

The box and the budget are the runner's, whatever the algorithm does (``Guard``):

- every population asked (``init``'s and ``ask``'s) is a numpy array of real numbers of
  shape (n, dim), n >= 1, finite, inside the problem's box; a list, None, a wrong width, an
  empty ask, NaN/inf or a candidate outside the box is refused (``RunRefused``, a
  ValueError naming the algorithm, the row and the coordinate). With
  ``out_of_bounds="clip"`` candidates outside the box are clipped into it instead, the
  algorithm is told the clipped rows, and the clipped rows are counted (``RunResult.clipped``);
- one ask may hold at most ``max(100 x the first population, 100,000)`` rows, and its
  evaluation at most half of the machine's memory (16 float64 arrays of its size): a larger
  ask is refused before it is evaluated;
- an iteration may ask at most ``max(100 x the first population, 10,000)`` rows (and no
  more than the whole evaluation budget) before ``tell`` advances ``state.iteration``: past
  that the run is refused (the no-progress rule);
- under an evaluation budget, an ask that would take the evaluations past the budget by
  more than one first population is not evaluated: the run stops with what it has, the
  unfinished iteration is not told, and ``RunResult.stopped`` is ``"evaluations"``
  (an optimizer whose iterations are no larger than its first population never meets it:
  the iteration that reaches the budget is evaluated whole, as before);
- ``Budget.seconds`` ends the run with its best so far (``stopped="seconds"``); a hanging
  ``init``, ``ask`` or ``tell`` is interrupted by SIGALRM where the run is in the main thread
  of a process with ``signal.setitimer`` (in another thread the limit is checked between
  asks only, so a call that never returns is not interrupted there);
- the initial redraws stop when the evaluation budget or the wall limit is spent: the last
  population drawn is told, and the run ends with ``iterations`` 0 and ``stopped`` set;
- ``best()`` at the end must be a candidate inside the box whose cost is no lower than
  the lowest cost told (a lying ``best`` is refused).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Any

import numpy as np

from uavbench.algorithms.base import Algorithm
from uavbench.checks import InputError, physical_memory
from uavbench.fused import fused_loop
from uavbench.problems.base import Problem

if TYPE_CHECKING:  # pandas is imported when a curve is first asked for (not in workers)
    import pandas as pd


@dataclass(frozen=True)
class Budget:
    """Stop after ``iterations`` iterations or ``evaluations`` function evaluations, first hit;
    ``seconds`` (optional) also ends the run, with its best so far, after that wall time.

    Iterations are whole: a run under an evaluation budget stops at the end of the
    iteration that reaches the budget, so it may pass it by less than one iteration's worth
    (the curve records the evaluations at every iteration).
    """

    iterations: int | None = 150
    evaluations: int | None = None
    seconds: float | None = None

    def __post_init__(self) -> None:
        for field in ("iterations", "evaluations"):
            value = getattr(self, field)
            if value is not None and (isinstance(value, bool) or not isinstance(value, int)
                                      or value <= 0):
                raise InputError(f"budget.{field}: expected a positive integer or null, "
                                 f"got {value!r}")
        seconds = self.seconds
        if seconds is not None and (isinstance(seconds, bool)
                                    or not isinstance(seconds, int | float)
                                    or not math.isfinite(seconds) or seconds <= 0):
            raise InputError(f"budget.seconds: expected a positive finite number of seconds or "
                             f"null, got {seconds!r}")
        if self.iterations is None and self.evaluations is None:
            raise InputError("budget: set iterations, evaluations or both")


STOP_REASONS = ("seconds", "evaluations", "redraws")


@dataclass(frozen=True)
class RunResult:
    """One run's outcome. ``stopped`` is None when the budget's iterations or evaluations
    ended the run; else why it ended early: ``"seconds"`` (``Budget.seconds`` passed),
    ``"evaluations"`` (an ask past the evaluation budget was not evaluated),
    ``"redraws"`` (the evaluation budget was spent redrawing the initial population).
    ``clipped`` counts the candidate rows clipped into the box (``out_of_bounds="clip"``),
    ``redraws`` the initial populations drawn again."""

    best_x: np.ndarray
    best_f: float
    evaluations: int              # the algorithm's function evaluations
    evaluations_discarded: int    # rows evaluated speculatively and discarded unseen
    iterations: int
    wall_time: float              # seconds
    trace: dict[str, np.ndarray]  # the curve's columns: iteration, evaluations, best
    stopped: str | None = None    # None, or one of STOP_REASONS
    clipped: int = 0              # candidate rows clipped into the box
    redraws: int = 0              # initial populations drawn again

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
    ``lowest`` is the lowest cost counted (a reported best below it is a lie).
    """

    computed: int = 0
    lowest: float = np.inf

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
        if rows:
            low = f.min()  # one reduction: min is NaN if any cost is NaN
            if not low > -np.inf:
                raise ValueError(f"problem {_name(problem)!r}: evaluate returned NaN or -inf; "
                                 f"costs must be in (-inf, +inf] (+inf marks an infeasible "
                                 f"candidate)")
            if low < self.lowest:
                self.lowest = float(low)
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


# ---- the run's bounds: candidates, rows, progress, wall time --------------------------------

OUT_OF_BOUNDS = ("refuse", "clip")
ASK_ROWS_FACTOR, ASK_ROWS_FLOOR = 100, 100_000      # one ask: max(100 first populations, 1e5)
STALL_ROWS_FACTOR, STALL_ROWS_FLOOR = 100, 10_000   # rows one iteration may ask before it ends
MEMORY_ARRAYS, MEMORY_FRACTION = 16, 0.5            # an ask's evaluation: 16 arrays its size
RULES = {
    "array": "init and ask return a numpy array of real numbers",
    "shape": "init and ask return shape (n, dim) with n >= 1",
    "finite": "candidates are finite (no NaN or inf)",
    "bounds": "every candidate lies in the problem's box (out_of_bounds='clip' clips and "
              "counts instead)",
    "rows": f"one ask holds at most max({ASK_ROWS_FACTOR} x the first population, "
            f"{ASK_ROWS_FLOOR:,}) rows",
    "memory": f"one ask's evaluation needs at most {MEMORY_FRACTION:.0%} of the machine's "
              f"memory ({MEMORY_ARRAYS} float64 arrays of its size)",
    "progress": "tell must advance state.iteration at the end of each iteration (at most "
                f"max({STALL_ROWS_FACTOR} x the first population, {STALL_ROWS_FLOOR:,}) rows, "
                f"and no more than the evaluation budget, per iteration)",
    "best": "best() reports a candidate inside the box and a cost no lower than the lowest "
            "cost it was told",
    "seconds": "budget.seconds passes only after the first population was told",
}


class RunRefused(InputError):
    """The runner refused what an algorithm did (one line, a ValueError); ``rule`` is its key
    in ``RULES``."""

    def __init__(self, algorithm: str, rule: str, message: str):
        super().__init__(f"algorithm {algorithm!r}: {message} (rule {rule}: {RULES[rule]})")
        self.rule = rule


class WallLimit(BaseException):  # noqa: N818 (not an error: an algorithm's ``except`` misses it)
    """Raised inside a call that passed its wall limit (a BaseException, so that an
    algorithm's ``except Exception`` cannot swallow it)."""


class _BudgetStop(Exception):  # noqa: N818
    """An ask past the evaluation budget: the run stops without evaluating it."""


@dataclass
class Clock:
    """A run's wall limit: ``deadline`` on ``time.perf_counter``'s clock, or None.

    ``fire`` is the SIGALRM handler's action: it raises ``WallLimit`` while the algorithm or
    the problem runs (``interruptible``), and only marks the limit passed while the runner
    does its own bookkeeping (which then stops at its next check)."""

    deadline: float | None = None
    interruptible: bool = False
    fired: bool = False

    def fire(self) -> None:
        self.fired = True
        if self.interruptible:
            raise WallLimit

    def expired(self) -> bool:
        return self.fired or (self.deadline is not None
                              and time.perf_counter() >= self.deadline)


def can_alarm() -> bool:
    """Whether SIGALRM can bound a call here: the main thread, with ``signal.setitimer``."""
    return hasattr(signal, "setitimer") and threading.current_thread() is threading.main_thread()


@contextmanager
def alarm(seconds: float | None, action: Callable[[], None]) -> Iterator[bool]:
    """Call ``action`` from a SIGALRM handler after ``seconds``; yields whether it is armed.

    Nested alarms compose: an outer timer that fires first is left in charge (nothing is
    armed), and one that fires later is re-armed afterwards with its remaining time and
    its own handler. Not armed (False) without ``seconds``, outside the main thread, or
    where the platform has no ``setitimer``."""
    if seconds is None or not can_alarm():
        yield False
        return
    outer_left, outer_interval = signal.getitimer(signal.ITIMER_REAL)
    if outer_left and outer_left <= seconds:
        yield False
        return
    outer_handler = signal.getsignal(signal.SIGALRM)
    began = time.monotonic()
    signal.signal(signal.SIGALRM, lambda signum, frame: action())
    signal.setitimer(signal.ITIMER_REAL, max(float(seconds), 1e-6))
    try:
        yield True
    finally:
        try:
            signal.setitimer(signal.ITIMER_REAL, 0)
        finally:
            signal.signal(signal.SIGALRM, outer_handler if outer_handler is not None
                          else signal.SIG_DFL)
            if outer_left:
                left = outer_left - (time.monotonic() - began)
                signal.setitimer(signal.ITIMER_REAL, max(left, 1e-6), outer_interval)


@dataclass
class Guard:
    """What the runner checks of every population an algorithm asks (the module's rules).

    ``first`` is the first population's rows (set by ``start``; the first ask's when an
    ``iterate`` is called without a guard), the unit of the row caps."""

    algorithm: str
    lower: np.ndarray
    upper: np.ndarray
    out_of_bounds: str = "refuse"
    evaluations: int | None = None       # the run's evaluation budget
    clock: Clock = dataclasses.field(default_factory=Clock)
    first: int = 0                       # 0: the next population checked is a first one
    max_rows: int = 0                    # the caps, set with ``first`` (``set_first``)
    stall_rows: int = 0
    clipped: int = 0
    redraws: int = 0
    stopped: str | None = None

    @classmethod
    def of(cls, algorithm: Algorithm, problem: Problem, out_of_bounds: str = "refuse",
           budget: Budget | None = None) -> Guard:
        if out_of_bounds not in OUT_OF_BOUNDS:
            raise InputError(f"run.out_of_bounds: expected one of {list(OUT_OF_BOUNDS)}, got "
                             f"{out_of_bounds!r}")
        lower, upper = check_bounds(problem)
        deadline = None if budget is None or budget.seconds is None \
            else time.perf_counter() + budget.seconds
        return cls(algorithm.name, lower, upper, out_of_bounds,
                   None if budget is None else budget.evaluations, Clock(deadline))

    def refuse(self, rule: str, message: str) -> RunRefused:
        return RunRefused(self.algorithm, rule, message)

    def candidates(self, X: Any, call: str, used: int | None = None, asked: int = 0,
                   iteration: int = 0) -> np.ndarray:
        """``X`` checked (and clipped, with ``out_of_bounds="clip"``) before it is evaluated.

        For an ask, ``used`` is the evaluations so far (an ask past the evaluation budget
        stops the run), ``asked`` the rows asked since iteration ``iteration`` began (past
        ``stall_rows`` the run is refused: no progress)."""
        if not isinstance(X, np.ndarray) or X.ndim != 2 or X.shape[1] != self.lower.shape[0] \
                or not X.shape[0] or X.dtype.kind not in "fiu":
            raise self._malformed(X, call)
        rows = X.shape[0]
        if used is not None and self.clock.deadline is not None and self.clock.expired():
            raise WallLimit  # checked between asks too (no alarm outside the main thread)
        if not self.first:
            self._check_memory(rows, call)
            self.set_first(rows)
        elif rows > self.max_rows:
            if rows > max(ASK_ROWS_FACTOR * self.first, ASK_ROWS_FLOOR):
                raise self.refuse("rows", f"{call} returned {rows:,} rows, first population "
                                  f"{self.first:,}")
            self._check_memory(rows, call)
        if used is not None:
            if asked + rows > self.stall_rows:
                raise self.refuse("progress", f"{asked + rows:,} rows asked since iteration "
                                  f"{iteration} began, and state.iteration has not advanced")
            if self.evaluations is not None and used + rows > self.evaluations + self.first:
                raise _BudgetStop
        if in_box(X, self.lower, self.upper):
            return X
        return self._outside(X, call)

    def set_first(self, rows: int) -> None:
        """The first population's rows, and the caps measured in them."""
        self.first = rows
        self.max_rows = min(max(ASK_ROWS_FACTOR * rows, ASK_ROWS_FLOOR),
                            _memory_rows(self.lower.shape[0]))
        self.stall_rows = max(STALL_ROWS_FACTOR * rows, STALL_ROWS_FLOOR)
        if self.evaluations is not None:  # nor more than the whole evaluation budget
            self.stall_rows = min(self.stall_rows, max(self.evaluations, rows))

    def _malformed(self, X: Any, call: str) -> RunRefused:
        dim = self.lower.shape[0]
        if not isinstance(X, np.ndarray):
            return self.refuse("array", f"{call} returned {type(X).__name__}, expected a numpy "
                               f"array of shape (n, {dim})")
        if X.dtype.kind not in "fiu":
            return self.refuse("array", f"{call} returned dtype {X.dtype}, expected real "
                               f"numbers")
        return self.refuse("shape", f"{call} returned shape {X.shape}, expected (n, {dim}) "
                           f"with n >= 1")

    def _check_memory(self, rows: int, call: str) -> None:
        dim = self.lower.shape[0]
        if rows > _memory_rows(dim):
            need, have = MEMORY_ARRAYS * 8 * rows * dim, _memory()
            raise self.refuse("memory", f"{call} returned {rows:,} rows x dim {dim}: "
                              f"evaluating them needs about {need / 2**30:.1f} GiB, this "
                              f"machine has {have / 2**30:.1f} GiB")

    def _outside(self, X: np.ndarray, call: str) -> np.ndarray:
        bad = ~np.isfinite(X)
        if bad.any():
            row, col = (int(i) for i in np.argwhere(bad)[0])
            raise self.refuse("finite", f"{call} row {row}, coordinate {col} is "
                              f"{float(X[row, col])!r}")
        out = (X < self.lower) | (X > self.upper)
        if self.out_of_bounds == "clip":
            self.clipped += int(out.any(axis=1).sum())
            return np.clip(X, self.lower, self.upper)
        row, col = (int(i) for i in np.argwhere(out)[0])
        raise self.refuse("bounds", f"{call} row {row}, coordinate {col} is "
                          f"{float(X[row, col])!r}, outside the box [{float(self.lower[col])!r}, "
                          f"{float(self.upper[col])!r}]")

    def check_best(self, x: Any, f: Any, counter: Counter) -> tuple[np.ndarray, float]:
        """The final ``best()``: a (dim,) candidate inside the box, a cost not below the
        lowest told (NaN refused)."""
        x = np.asarray(x, dtype=np.float64)
        f = float(f)
        dim = self.lower.shape[0]
        if x.shape != (dim,):
            raise self.refuse("best", f"best() returned x of shape {x.shape}, expected ({dim},)")
        if np.isnan(f) or f < counter.lowest:
            raise self.refuse("best", f"best() reports the cost {f!r}, but the lowest cost it "
                              f"was told is {counter.lowest!r}")
        if counter.computed and not (np.all(x >= self.lower) and np.all(x <= self.upper)):
            raise self.refuse("best", "best() returned x outside the box")
        return x, f


def in_box(X: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    """``(X >= lower).all() and (X <= upper).all()`` (NaN fails both), compiled for C-ordered
    float64 populations where kernels are on (``numerics.box.inside``, one pass)."""
    if X.dtype == np.float64 and X.flags.c_contiguous and _compiled_box():
        from uavbench.numerics.box import inside

        return inside(X, lower, upper)
    return bool((X >= lower).all() and (X <= upper).all())


@functools.cache
def _compiled_box() -> bool:
    from uavbench.numerics import kernels_enabled

    return kernels_enabled()


@functools.cache
def _memory() -> int:
    return physical_memory()


def _memory_rows(dim: int) -> int:
    """The most rows whose evaluation fits the memory rule (16 float64 arrays of their size
    in half of the machine's memory)."""
    return int(MEMORY_FRACTION * _memory()) // (MEMORY_ARRAYS * 8 * max(dim, 1))


def start(algorithm: Algorithm, params: Any, problem: Problem, rng: np.random.Generator,
          counter: Counter, max_redraws: int = 0, *, guard: Guard | None = None) -> Any:
    """Initialise the algorithm and tell it its first population.

    With ``max_redraws > 0`` the whole initial population is drawn again (the algorithm's
    own ``init``), up to that many times, until one candidate has a finite cost; every
    redraw's evaluations are counted. This suite's protocol choice (docs/fidelity.md §P9), the
    same for every algorithm: ``initialisation.max_redraws`` in the config. The redraws
    stop early when the guard's evaluation budget is spent (``guard.stopped = "redraws"``)
    or its wall limit passed (``"seconds"``); the last population drawn is told.
    """
    guard = guard or Guard.of(algorithm, problem)
    lower, upper = guard.lower, guard.upper
    state, X = algorithm.init(params, lower, upper, rng)
    guard.first = 0  # every draw is a first population
    X = guard.candidates(X, "init")
    fitness = counter.evaluate(problem, X)
    for _ in range(0 if np.isfinite(fitness).any() else max_redraws):
        if guard.evaluations is not None and counter.computed >= guard.evaluations:
            guard.stopped = "redraws"
            break
        if guard.clock.expired():
            guard.stopped = "seconds"
            break
        state, X = algorithm.init(params, lower, upper, rng)
        guard.first, guard.redraws = 0, guard.redraws + 1
        X = guard.candidates(X, "init")
        fitness = counter.evaluate(problem, X)
        if np.isfinite(fitness).any():
            break
    state = algorithm.tell(params, state, X, fitness)
    if not isinstance(getattr(state, "iteration", None), int | np.integer):
        raise guard.refuse("progress", f"tell returned {type(state).__name__} without an "
                           f"integer 'iteration' (extend uavbench.algorithms.base.Counters)")
    return state


def check_bounds(problem: Problem) -> tuple[np.ndarray, np.ndarray]:
    """The problem's box as two float64 (dim,) arrays, lower <= upper, finite."""
    name = getattr(problem, "name", type(problem).__name__)
    lower, upper = (np.ascontiguousarray(b, dtype=np.float64) for b in problem.bounds)
    dim = int(problem.dim)
    if lower.shape != (dim,) or upper.shape != (dim,):
        raise ValueError(f"problem {name!r}: bounds have shapes {lower.shape} and {upper.shape}, "
                         f"expected ({dim},) for dim = {dim}")
    if not (np.isfinite(lower).all() and np.isfinite(upper).all() and (lower <= upper).all()):
        raise ValueError(f"problem {name!r}: bounds must be finite with lower <= upper")
    return lower, upper


def iterate(algorithm: Algorithm, params: Any, state: Any, problem: Problem,
            rng: np.random.Generator, counter: Counter, *, guard: Guard | None = None) -> Any:
    """Ask, evaluate and tell until the algorithm completes one more iteration.

    Every ask is checked by ``guard`` (the module's rules; a fresh one on the problem's
    box when None): an iteration that asks more than ``guard.stall_rows`` rows without
    ``tell`` advancing ``state.iteration`` is refused (the no-progress rule)."""
    guard = guard or Guard.of(algorithm, problem)
    begun = state.iteration
    asked = 0
    while state.iteration <= begun:
        state, X = algorithm.ask(params, state, rng)
        X = guard.candidates(X, "ask", counter.computed - state.discarded, asked, begun)
        asked += X.shape[0]
        state = algorithm.tell(params, state, X, counter.evaluate(problem, X))
    return state


def run(algorithm: Algorithm, params: Any, problem: Problem, budget: Budget,
        rng: np.random.Generator, max_redraws: int = 0, fused: bool = True,
        out_of_bounds: str = "refuse") -> RunResult:
    """One optimisation run; the best-so-far is recorded after every iteration.

    With ``fused=True`` the iterations go through the fused loop registered for this
    algorithm and the problem's kind (``uavbench.fused.FUSED``), where there is one: the
    same numbers as the generic ask -> evaluate -> tell loop, every cost it returns checked
    and counted here as ``evaluate``'s are. ``fused=False`` always takes the generic loop.
    Every ask is bounded by the module's rules; ``out_of_bounds`` is ``"refuse"`` or
    ``"clip"``. A run stopped early (``RunResult.stopped``) keeps the best and the curve of
    its last whole iteration; its ``evaluations`` count every row evaluated.
    """
    t0 = time.perf_counter()
    counter = Counter()
    params = with_horizon(params, budget)
    guard = Guard.of(algorithm, problem, out_of_bounds, budget)
    clock, state, stopped = guard.clock, None, None
    trace: list[tuple[int, int, float]] = []
    loop = fused_loop(algorithm.name, problem) if fused else None
    with alarm(budget.seconds, clock.fire):
        try:
            clock.interruptible = True
            first = start(algorithm, params, problem, rng, counter, max_redraws, guard=guard)
            first_best = algorithm.best(first)[1]
            clock.interruptible = False
            state, stopped = first, guard.stopped
            trace.append((0, counter.computed - state.discarded, first_best))
            while stopped is None and not _spent(budget, state.iteration, trace[-1][1]):
                if clock.expired():
                    stopped = "seconds"
                    break
                chunk = None if loop is None else _fused_step(loop, params, state, rng, problem,
                                                              budget, counter, trace)
                if chunk is not None:
                    state = chunk
                    continue
                try:
                    clock.interruptible = True
                    new = iterate(algorithm, params, state, problem, rng, counter, guard=guard)
                    new_best = algorithm.best(new)[1]
                    clock.interruptible = False
                except _BudgetStop:
                    clock.interruptible = False
                    stopped = "evaluations"
                    break
                state = new
                trace.append((int(state.iteration), counter.computed - state.discarded,
                              new_best))
        except WallLimit:
            clock.interruptible = False
            if state is None:
                raise guard.refuse("seconds", f"budget.seconds = {budget.seconds} passed "
                                   f"before the first population was told (a hanging init, "
                                   f"ask or tell, or a slow problem)") from None
            stopped = "seconds"
    best_x, best_f = guard.check_best(*algorithm.best(state), counter)
    used = counter.computed - state.discarded if stopped else trace[-1][1]
    columns = list(zip(*trace, strict=True))
    return RunResult(best_x=best_x.copy(), best_f=best_f, evaluations=int(used),
                     evaluations_discarded=int(state.discarded),
                     iterations=int(state.iteration), wall_time=time.perf_counter() - t0,
                     trace={"iteration": np.array(columns[0], dtype=np.int64),
                            "evaluations": np.array(columns[1], dtype=np.int64),
                            "best": np.array(columns[2], dtype=np.float64)},
                     stopped=stopped, clipped=guard.clipped, redraws=guard.redraws)


def _fused_step(loop: Callable, params: Any, state: Any, rng: np.random.Generator,
                problem: Problem, budget: Budget, counter: Counter, trace: list) -> Any:
    """Up to ``FUSED_CHUNK`` iterations in one compiled loop: the new state, or None when
    the loop declines.

    Every cost is checked and counted here, and ``trace`` gets the rows the iterations one
    at a time would have recorded. Not interruptible: a chunk is bounded, and the wall
    limit is checked after it."""
    left = _left(budget.iterations, state.iteration)
    done = loop(params, state, rng, problem, FUSED_CHUNK if left is None
                else min(left, FUSED_CHUNK), _left(budget.evaluations, trace[-1][1]))
    if done is None or not len(done[2]):
        return None
    new, costs, rows, after = done
    counter.count(problem, costs, int(np.sum(rows)), copy=False)
    first_iteration = new.iteration - len(rows) + 1
    evaluations = (trace[-1][1] + np.cumsum(rows)).tolist()
    trace.extend(zip(range(first_iteration, new.iteration + 1), evaluations,
                     np.asarray(after, dtype=np.float64).tolist(), strict=True))
    return new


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
