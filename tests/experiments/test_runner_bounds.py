"""The box and the budget are the runner's: what any algorithm asks is checked and bounded.

The cheating toys of ``tests/plugin_pkg`` (``toy_plugin.cheats``) run through
``experiments.runner.run`` as a sweep would run them: refused with the algorithm and the
rule named, or stopped and recorded (issue 32 item 4, issue 33 item 2).
"""

from __future__ import annotations

import signal
import threading
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments import runner
from uavbench.experiments.runner import Budget, RunRefused, RunResult, run
from uavbench.problems import Sphere

PACKAGE = Path(__file__).resolve().parents[1] / "plugin_pkg"


@pytest.fixture
def toys(monkeypatch):
    """The toy plug-in package importable (no entry points needed here)."""
    import sys

    monkeypatch.syspath_prepend(str(PACKAGE))
    from toy_plugin import cheats, opt

    yield opt, cheats
    for name in [m for m in sys.modules if m.startswith("toy_plugin")]:
        del sys.modules[name]


def _run(algorithm, budget: Budget, problem=None, **kwargs) -> RunResult:
    problem = problem or Sphere(dim=3, lower_bound=1.0, upper_bound=5.0)
    return run(algorithm, algorithm.Params(), problem, budget, np.random.default_rng(0),
               **kwargs)


def _asking(algorithm, name: str, change):
    """A copy of ``algorithm`` whose asks pass through ``change(X, state)``."""
    def ask(params, state, rng):
        state, X = algorithm.ask(params, state, rng)
        return state, change(X, state)

    return replace(algorithm, name=name, ask=ask)


# ---- candidates: the box, finite values, shapes -------------------------------------------


def test_a_candidate_outside_the_box_is_refused_naming_the_algorithm_row_and_coordinate(toys):
    _, cheats = toys
    with pytest.raises(ValueError, match=r"^algorithm 'toyrs_zeros': ask row 0, coordinate 0 "
                       r"is 0\.0, outside the box \[1\.0, 5\.0\] \(rule bounds: ") as refused:
        _run(cheats.ZEROS, Budget(iterations=5))
    assert refused.value.rule == "bounds" and "\n" not in str(refused.value)


def test_out_of_bounds_clip_clips_counts_and_tells_the_clipped_rows(toys):
    _, cheats = toys
    result = _run(cheats.ZEROS, Budget(iterations=5), out_of_bounds="clip")
    assert result.best_f == 3.0 and result.best_x.tolist() == [1.0, 1.0, 1.0]  # not the origin
    assert result.clipped == 5 * 20  # every asked row of 5 iterations, none of init's
    assert result.stopped is None
    with pytest.raises(ValueError, match=r"run.out_of_bounds: expected one of \['refuse', "
                       r"'clip'\], got 'wrap'"):
        _run(cheats.ZEROS, Budget(iterations=5), out_of_bounds="wrap")


@pytest.mark.parametrize(("value", "shown"), [(np.nan, "nan"), (np.inf, "inf"),
                                              (-np.inf, "-inf")])
def test_nan_and_inf_candidates_are_refused_even_when_clipping(toys, value, shown):
    opt, _ = toys

    def poison(X, state):
        X = X.copy()
        X[2, 1] = value
        return X

    broken = _asking(opt.ALGORITHM, "toyrs_nan", poison)
    for mode in ("refuse", "clip"):
        with pytest.raises(RunRefused, match=rf"'toyrs_nan': ask row 2, coordinate 1 is "
                           rf"{shown} \(rule finite"):
            _run(broken, Budget(iterations=3), out_of_bounds=mode)


@pytest.mark.parametrize(("toy", "rule", "detail"), [
    ("LISTS", "array", "ask returned list, expected a numpy array of shape (n, 3)"),
    ("NONE", "array", "ask returned NoneType"),
    ("EMPTY", "shape", "ask returned shape (0, 3), expected (n, 3) with n >= 1"),
    ("WIDE", "shape", "ask returned shape (20, 4)")])
def test_lists_none_empty_and_wrong_widths_are_refused_with_their_rule(toys, toy, rule, detail):
    _, cheats = toys
    with pytest.raises(RunRefused) as refused:
        _run(getattr(cheats, toy), Budget(iterations=3), Sphere(dim=3))
    assert refused.value.rule == rule and detail in str(refused.value)
    assert str(refused.value).startswith(f"algorithm '{getattr(cheats, toy).name}': ")


def test_complex_or_object_candidates_are_refused(toys):
    opt, _ = toys
    broken = _asking(opt.ALGORITHM, "toyrs_complex", lambda X, state: X.astype(complex))
    with pytest.raises(RunRefused, match=r"ask returned dtype complex128, expected real"):
        _run(broken, Budget(iterations=2), Sphere(dim=3))


# ---- rows, memory, progress ----------------------------------------------------------------


@pytest.mark.timeout(30)  # the 2e7-row ask ran 100 M evaluations before the runner bounded it
def test_a_huge_ask_is_refused_before_it_is_evaluated(toys):
    _, cheats = toys
    seen = []

    class Watched(Sphere):
        def evaluate(self, X):
            seen.append(len(X))
            return super().evaluate(X)

    with pytest.raises(RunRefused, match=r"'toyrs_huge': ask returned 20,000,000 rows, first "
                       r"population 20 \(rule rows: one ask holds at most max\(100 x the first "
                       r"population, 100,000\) rows\)"):
        _run(cheats.HUGE, Budget(iterations=5), Watched(dim=3))
    assert seen == [20]  # only the first population was evaluated


def test_an_ask_past_the_memory_estimate_is_refused(toys, monkeypatch):
    opt, _ = toys
    monkeypatch.setattr(runner, "_memory", lambda: 2**20)  # a 1 MiB machine
    big = _asking(opt.ALGORITHM, "toyrs_big",
                  lambda X, state: np.broadcast_to(X[:1], (2000, X.shape[1])))
    assert runner._memory_rows(3) == 1365  # half of 1 MiB in 16 float64 arrays of 3 columns
    with pytest.raises(RunRefused, match=r"ask returned 2,000 rows x dim 3: evaluating them "
                       r"needs about 0\.0 GiB, this machine has 0\.0 GiB \(rule memory"):
        _run(big, Budget(iterations=3), Sphere(dim=3))


@pytest.mark.timeout(30)  # looped for ever under budget.evaluations=2000 before
@pytest.mark.parametrize(("budget", "rows"), [(Budget(iterations=None, evaluations=2000),
                                              "2,020"), (Budget(iterations=5), "10,020")])
def test_a_tell_that_never_advances_the_iteration_is_stopped(toys, budget, rows):
    _, cheats = toys
    with pytest.raises(RunRefused, match=rf"^algorithm 'toyrs_noadvance': {rows} rows asked "
                       r"since iteration 0 began, and state.iteration has not advanced \(rule "
                       r"progress: tell must advance state.iteration"):
        _run(cheats.NOADVANCE, budget, Sphere(dim=3))


def test_a_lying_best_is_refused(toys):
    _, cheats = toys
    with pytest.raises(RunRefused, match=r"'toyrs_liar': best\(\) reports the cost .* but the "
                       r"lowest cost it was told is .* \(rule best"):
        _run(cheats.LIAR, Budget(iterations=3), Sphere(dim=3))


# ---- the evaluation budget: oversized asks and the initial redraws -------------------------


def test_an_ask_past_the_evaluation_budget_stops_the_run_untold(toys):
    opt, _ = toys
    told = []

    def tell(params, state, X, fitness):
        told.append(len(X))
        return opt.ALGORITHM.tell(params, state, X, fitness)

    # asks ten first populations at once: 20, then 200-row iterations
    wide = _asking(replace(opt.ALGORITHM, tell=tell), "toyrs_wide_asks",
                   lambda X, state: np.repeat(X, 10, axis=0))
    result = _run(wide, Budget(iterations=None, evaluations=500), Sphere(dim=3))
    # 20 + 200 + 200 = 420; the next 200 would end at 620, past 500 + one first population
    assert (result.evaluations, result.iterations, result.stopped) == (420, 2, "evaluations")
    assert told == [20, 200, 200] and result.trace["evaluations"].tolist() == [20, 220, 420]


def test_an_iteration_reaching_the_budget_is_still_evaluated_whole():
    pso = ALGORITHMS["pso"]
    result = run(pso, replace(pso.Params(), population_size=24), Sphere(dim=4),
                 Budget(iterations=None, evaluations=590), np.random.default_rng(0))
    assert (result.evaluations, result.stopped) == (600, None)  # 24 x 25 rows


class Infeasible(Sphere):
    """Every candidate infeasible: the initial redraws never find a finite cost."""

    def evaluate(self, X):
        return np.full(len(X), np.inf)


def test_redraws_stop_when_the_evaluation_budget_is_spent():
    pso = ALGORITHMS["pso"]
    params = replace(pso.Params(), population_size=20)
    result = run(pso, params, Infeasible(dim=4), Budget(iterations=None, evaluations=2000),
                 np.random.default_rng(0), max_redraws=1000)
    # 20,020 evaluations (1,000 redraws of 20) before: now the budget's 2,000
    assert (result.evaluations, result.iterations, result.redraws) == (2000, 0, 99)
    assert result.stopped == "redraws" and result.best_f == np.inf
    plain = run(pso, params, Infeasible(dim=4), Budget(iterations=3), np.random.default_rng(0),
                max_redraws=5)
    assert (plain.redraws, plain.stopped, plain.iterations) == (5, None, 3)


# ---- the wall limit ------------------------------------------------------------------------


@pytest.mark.parametrize("seconds", [0, -1.0, float("nan"), float("inf"), True, "5"])
def test_budget_seconds_must_be_a_positive_finite_number(seconds):
    with pytest.raises(ValueError, match=r"^budget.seconds: expected a positive finite number"):
        Budget(iterations=5, seconds=seconds)
    assert Budget(iterations=5, seconds=2).seconds == 2


@pytest.mark.timeout(30)  # a hanging ask hung the run (and a whole sweep) before
def test_a_hanging_ask_is_ended_by_the_wall_limit_with_its_best_so_far(toys):
    _, cheats = toys
    began = time.perf_counter()
    result = _run(cheats.HANG, Budget(iterations=50, seconds=1.0), Sphere(dim=3))
    assert time.perf_counter() - began < 10
    assert (result.stopped, result.iterations) == ("seconds", 2)  # it hangs from iteration 2
    assert np.isfinite(result.best_f) and result.trace["iteration"].tolist() == [0, 1, 2]
    assert result.best_f == result.trace["best"][-1]


@pytest.mark.timeout(30)
def test_the_wall_limit_gives_an_outer_alarm_back(toys):
    _, cheats = toys
    fired = []
    previous = signal.signal(signal.SIGALRM, lambda *_: fired.append(1))
    try:
        signal.setitimer(signal.ITIMER_REAL, 20.0)
        _run(cheats.HANG, Budget(iterations=50, seconds=0.5), Sphere(dim=3))
        left, _ = signal.getitimer(signal.ITIMER_REAL)
        assert 15.0 < left < 20.0 and not fired  # re-armed with what was left of it
        assert signal.getsignal(signal.SIGALRM) is not runner.signal.SIG_DFL
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.timeout(30)
def test_outside_the_main_thread_the_wall_limit_is_checked_between_asks(toys):
    opt, _ = toys

    def slow(X, state):
        time.sleep(0.02)
        return X

    slowly = _asking(opt.ALGORITHM, "toyrs_slow", slow)
    results = []
    worker = threading.Thread(target=lambda: results.append(
        _run(slowly, Budget(iterations=10_000, seconds=0.3), Sphere(dim=3))))
    worker.start()
    worker.join(20)
    (result,) = results
    assert result.stopped == "seconds" and 0 < result.iterations < 10_000


def test_a_wall_limit_that_is_not_reached_changes_no_number():
    pso = ALGORITHMS["pso"]
    params = replace(pso.Params(), population_size=30)
    runs = [run(pso, params, Sphere(dim=5), Budget(iterations=20, seconds=seconds),
                np.random.default_rng(7)) for seconds in (None, 600.0)]
    assert runs[0].best_f == runs[1].best_f and runs[1].stopped is None
    assert np.array_equal(runs[0].trace["best"], runs[1].trace["best"])


def test_a_run_result_of_the_old_fields_still_builds():
    result = RunResult(np.zeros(2), 1.0, 10, 0, 1, 0.1, {"iteration": np.arange(2)})
    assert (result.stopped, result.clipped, result.redraws) == (None, 0, 0)


def test_the_compiled_box_test_gives_numpys_verdict():
    from uavbench.numerics.box import inside

    rng = np.random.default_rng(5)
    lower, upper = np.full(7, -1.0), np.full(7, 2.0)
    for trial in range(300):
        X = rng.uniform(-1.2, 2.2, size=(int(rng.integers(1, 9)), 7))
        if trial % 3 == 0:  # mostly inside, a few on the bounds, NaN, inf, -0.0
            X = np.clip(X, -1.0, 2.0)
            X[rng.random(X.shape) < 0.05] = rng.choice([np.nan, np.inf, -np.inf, -1.0, 2.0,
                                                        -0.0])
        expected = bool((X >= lower).all() and (X <= upper).all())
        assert inside(X, lower, upper) is expected
        assert runner.in_box(X, lower, upper) is expected
        assert runner.in_box(np.asfortranarray(X), lower, upper) is expected  # numpy's path
