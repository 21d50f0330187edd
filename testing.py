"""The conformance kit: ``check_algorithm(algorithm)`` runs the contract an optimizer must meet.

Call it from a plugin's own pytest (as scikit-learn's ``check_estimator`` or gymnasium's
env checker)::

    from uavbench.testing import check_algorithm
    from my_pkg.opt import ALGORITHM

    def test_my_optimizer_meets_the_contract():
        check_algorithm(ALGORITHM)

Each rule runs the optimizer through the suite's own runner on a small box-bounded sphere
(an asymmetric box, so a centred optimizer cannot pass the bounds rule by luck) and raises
``ContractError`` (an ``AssertionError``) naming the broken rule. The rules, in order
(``RULES``): interface, shapes, bounds, counted evaluations, monotone best, one iterate =
one iteration, infeasible start, same seed same history, different seeds differ, no global
random state, budget respected, and for an optimizer with a fused loop registered on the
terrain problem (``uavbench.fused.FUSED``), fused loops: its run on the embedded terrain E1
(spherical paths) through the fused loop is the same run asked and told (curve, best,
evaluations, the generator's state).
"""

from __future__ import annotations

import dataclasses
import random
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from uavbench.algorithms.base import Algorithm
from uavbench.experiments.runner import (
    Budget,
    Counter,
    RunResult,
    iterate,
    run,
    start,
    with_horizon,
)
from uavbench.problems.benchmarks import Sphere

RULES = ("interface", "shapes", "bounds", "counted evaluations", "monotone best",
         "one iterate = one iteration", "infeasible start", "same seed same history",
         "different seeds differ", "no global random state", "budget respected",
         "fused loops")


class ContractError(AssertionError):
    """A broken rule of the Algorithm contract; ``rule`` is its name in ``RULES``."""

    def __init__(self, rule: str, message: str):
        super().__init__(f"[{rule}] {message}")
        self.rule = rule


@dataclasses.dataclass(frozen=True)
class _Watched(Sphere):
    """A sphere that keeps every batch it evaluates and refuses to run past ``max_rows``.

    The first ``infeasible_rows`` rows it evaluates cost ``+inf`` (an all-infeasible start).
    """

    max_rows: int = 10**6
    infeasible_rows: int = 0
    seen: list = dataclasses.field(default_factory=list, compare=False)

    def evaluate(self, X: np.ndarray) -> np.ndarray:
        X = np.asarray(X)
        done = sum(len(b) for b in self.seen)
        if done + len(X) > self.max_rows:
            raise ContractError("budget respected", f"asked for {done + len(X)} evaluations "
                                f"where the run needs at most {self.max_rows}: does tell "
                                f"advance State.iteration at the end of a generation?")
        self.seen.append(np.array(X, copy=True))
        f = np.sum(np.asarray(X, dtype=np.float64) ** 2, axis=1) if X.ndim == 2 else None
        if f is None:
            raise ContractError("shapes", f"ask returned an array of shape {X.shape}; "
                                f"expected (n, {self.dim})")
        k = min(max(self.infeasible_rows - done, 0), len(f))
        f[:k] = np.inf
        return f


def check_algorithm(algorithm: Algorithm, params: Any = None, *, dim: int = 5,
                    iterations: int = 6, seed: int = 0, stochastic: bool = True,
                    max_rows_per_iteration: int = 10_000, infeasible_rows: int | None = None,
                    rules: Sequence[str] = RULES) -> list[str]:
    """Run the ``rules`` (default: all of ``RULES``); raise ``ContractError`` at the first broken.

    ``params`` defaults to ``algorithm.Params()`` (pass a smaller population to go faster);
    ``stochastic=False`` skips "different seeds differ" for a deterministic optimizer;
    ``max_rows_per_iteration`` bounds the evaluations one iteration may ask for;
    ``infeasible_rows`` is how many first evaluations cost +inf in "infeasible start"
    (default: the first population). Returns the names of the rules checked.
    """
    unknown = [r for r in rules if r not in RULES]
    if unknown:
        raise ValueError(f"check_algorithm.rules: unknown {unknown}; known: {list(RULES)}")
    want = set(rules) | {"interface"}
    params = _check_interface(algorithm, params)
    cap = max_rows_per_iteration * (iterations + 2)

    def problem(**kwargs) -> _Watched:
        return _Watched(dim=dim, lower_bound=-2.0, upper_bound=3.0, max_rows=cap, **kwargs)

    def go(rng_seed: int, watched: _Watched | None = None, budget: Budget | None = None,
           ) -> tuple[RunResult, _Watched]:
        watched = watched or problem()
        result = _guarded(lambda: run(algorithm, params, watched,
                                      budget or Budget(iterations=iterations),
                                      np.random.default_rng(rng_seed)))
        return result, watched

    outer_np, outer_py = np.random.get_state(), random.getstate()  # noqa: NPY002
    try:
        np.random.seed(12345)  # noqa: NPY002 (a known global state: does a run touch it?)
        random.seed(12345)
        before_np, before_py = np.random.get_state(), random.getstate()  # noqa: NPY002
        result, watched = go(seed)
        if "no global random state" in want:
            _check_global_state(before_np, before_py)
        if want & {"shapes", "bounds", "counted evaluations", "monotone best",
                   "one iterate = one iteration"}:
            _check_run(result, watched, dim, iterations)
        if "one iterate = one iteration" in want:
            _check_one_iterate(algorithm, params, problem(), seed)
        if "infeasible start" in want:
            _check_infeasible_start(go, problem, seed, infeasible_rows)
        if "same seed same history" in want and not _same(result, go(seed)[0]):
            raise ContractError("same seed same history", "two runs with the same seed gave "
                                "different best-so-far curves or best_x")
        if "different seeds differ" in want and stochastic and _same(result, go(seed + 1)[0]):
            raise ContractError("different seeds differ", f"seeds {seed} and {seed + 1} gave "
                                f"the same run (stochastic=False for a deterministic optimizer)")
        if "no global random state" in want:
            np.random.seed(54321)  # noqa: NPY002 (the kit inspects the global state)
            random.seed(54321)
            if not _same(result, go(seed)[0]):
                raise ContractError("no global random state", "the run changed with the "
                                    "global numpy/random state: draw from the rng argument "
                                    "only")
        if "budget respected" in want:
            _check_budget(go, result)
        if "fused loops" in want:
            _check_fused_loops(algorithm, params, seed, iterations)
    finally:
        np.random.set_state(outer_np)  # noqa: NPY002 (the kit inspects the global state)
        random.setstate(outer_py)
    return [r for r in RULES if r in want]


def _check_interface(algorithm: Algorithm, params: Any) -> Any:
    if not isinstance(algorithm, Algorithm):
        raise ContractError("interface", f"expected a uavbench.Algorithm, got "
                            f"{type(algorithm).__name__}")
    for name in ("init", "ask", "tell", "best"):
        if not callable(getattr(algorithm, name)):
            raise ContractError("interface", f"Algorithm.{name} is not callable")
    if not (dataclasses.is_dataclass(algorithm.Params)
            and algorithm.Params.__dataclass_params__.frozen):
        raise ContractError("interface", "Algorithm.Params must be a frozen dataclass")
    try:
        params = algorithm.Params() if params is None else params
    except Exception as error:
        raise ContractError("interface", f"Params() with its defaults failed: {error}") from None
    if not isinstance(params, algorithm.Params):
        raise ContractError("interface", f"params must be an {algorithm.Params.__name__}")
    return params


def _guarded(step: Callable[[], Any]) -> Any:
    """Run ``step``; a missing counter on the State is the interface rule."""
    try:
        return step()
    except AttributeError as error:
        if "iteration" in str(error) or "discarded" in str(error):
            raise ContractError("interface", f"the State lacks a counter: {error} (extend "
                                f"uavbench.algorithms.base.Counters)") from None
        raise


def _check_run(result: RunResult, watched: _Watched, dim: int, iterations: int) -> None:
    lower, upper = watched.bounds
    for X in watched.seen:
        if X.ndim != 2 or X.shape[1] != dim or X.shape[0] < 1:
            raise ContractError("shapes", f"ask returned shape {X.shape}; expected (n, {dim})")
        if np.isnan(X).any():
            raise ContractError("shapes", "ask returned NaN candidates")
        if np.any(X < lower) or np.any(X > upper):
            raise ContractError("bounds", f"a candidate outside [{lower[0]}, {upper[0]}]: "
                                f"min {X.min():.6g}, max {X.max():.6g}")
    if np.asarray(result.best_x).shape != (dim,):
        raise ContractError("shapes", f"best(state) gave x of shape "
                            f"{np.asarray(result.best_x).shape}; expected ({dim},)")
    rows = sum(len(X) for X in watched.seen)
    if result.evaluations_discarded < 0 or \
            result.evaluations != rows - result.evaluations_discarded:
        raise ContractError("counted evaluations", f"{rows} rows evaluated, "
                            f"{result.evaluations_discarded} discarded, but the run counts "
                            f"{result.evaluations}")
    if np.any(np.diff(result.curve["evaluations"]) < 0):
        raise ContractError("counted evaluations", "the evaluation count went down")
    best = result.curve["best"].to_numpy()
    if np.isnan(best).any() or np.any(np.diff(best) > 0):
        raise ContractError("monotone best", f"the best-so-far rose or was NaN: {best.tolist()}")
    if result.iterations != iterations:
        raise ContractError("one iterate = one iteration", f"a run of {iterations} "
                            f"iterations ended at iteration {result.iterations}")


def _check_one_iterate(algorithm: Algorithm, params: Any, problem: _Watched, seed: int) -> None:
    rng = np.random.default_rng(seed)
    params = with_horizon(params, Budget(iterations=3))  # as run() hands the horizon
    state = _guarded(lambda: start(algorithm, params, problem, rng, Counter()))
    if state.iteration != 0:
        raise ContractError("one iterate = one iteration", f"State.iteration is "
                            f"{state.iteration} after the first tell; expected 0")
    for t in (1, 2, 3):
        state = iterate(algorithm, params, state, problem, rng, Counter())
        if state.iteration != t:
            raise ContractError("one iterate = one iteration", f"State.iteration jumped to "
                                f"{state.iteration}; expected {t}")


def _check_infeasible_start(go: Callable, problem: Callable, seed: int,
                            rows: int | None) -> None:
    if rows is None:
        first, _ = go(seed)
        rows = int(first.curve["evaluations"].iloc[0])  # the first population's size
    watched = problem(infeasible_rows=rows)
    try:
        with np.errstate(invalid="raise", divide="raise", over="raise"):
            result, _ = go(seed, watched)
    except FloatingPointError as error:
        raise ContractError("infeasible start", f"an all-infeasible first population "
                            f"produced an invalid floating-point operation: {error}") from None
    x = np.asarray(result.best_x, dtype=np.float64)
    if np.isnan(result.curve["best"]).any() or np.isnan(x).any():
        raise ContractError("infeasible start", "NaN in the best-so-far after an "
                            "all-infeasible first population")
    if not np.isfinite(result.best_f):
        raise ContractError("infeasible start", "no finite cost found after an "
                            "all-infeasible first population (the rest of the box is feasible)")


def _check_global_state(before_np: tuple, before_py: object) -> None:
    after_np = np.random.get_state()  # noqa: NPY002 (the kit inspects the global state)
    if not (after_np[0] == before_np[0] and np.array_equal(after_np[1], before_np[1])
            and after_np[2:] == before_np[2:]) or random.getstate() != before_py:
        raise ContractError("no global random state", "a run changed numpy's global random "
                            "state (np.random.*) or the random module's: draw from the rng "
                            "argument only")


def _check_budget(go: Callable, reference: RunResult) -> None:
    per_iteration = int(np.max(np.diff(reference.curve["evaluations"]), initial=1))
    first = int(reference.curve["evaluations"].iloc[0])
    target = first + 2 * max(per_iteration, 1) + 1
    result, _ = go(0, budget=Budget(iterations=None, evaluations=target))
    if result.evaluations < target:
        raise ContractError("budget respected", f"a run with an evaluation budget of "
                            f"{target} stopped at {result.evaluations}")
    if result.evaluations >= target + per_iteration + first:
        raise ContractError("budget respected", f"a run with an evaluation budget of "
                            f"{target} went on to {result.evaluations}")


def _check_fused_loops(algorithm: Algorithm, params: Any, seed: int,
                       iterations: int) -> None:
    """With a fused loop registered for (this algorithm, "terrain"): the run through it
    must be the run asked and told, over at least 40 iterations (the curves of shorter runs
    may not have moved yet)."""
    from uavbench.fused import fused_loop
    from uavbench.problems import build_problem
    from uavbench.problems.terrain.scenario import read_config

    # E1's spherical paths: feasible ones within a few draws, so the runs search
    terrain = build_problem({**read_config("e1"), "data_dir": None, "encoding": "spherical"})
    if fused_loop(algorithm.name, terrain) is None:
        return
    results, states = [], []
    for fused in (False, True):
        rng = np.random.default_rng(seed)
        results.append(_guarded(lambda rng=rng, fused=fused: run(
            algorithm, params, terrain, Budget(iterations=max(iterations, 40)), rng,
            max_redraws=1000, fused=fused)))
        states.append(rng.bit_generator.state)
    told, looped = results
    if not (_same(told, looped) and told.best_f == looped.best_f and states[0] == states[1]):
        raise ContractError("fused loops", "the run through the fused loop (uavbench.fused) "
                            "is not the run asked and told (curve, best, evaluations or the "
                            "generator's draws differ)")


def _same(a: RunResult, b: RunResult) -> bool:
    return (a.curve["best"].tolist() == b.curve["best"].tolist()
            and np.array_equal(a.best_x, b.best_x)
            and a.curve["evaluations"].tolist() == b.curve["evaluations"].tolist())
