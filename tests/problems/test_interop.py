"""The problems in other frameworks, each driven by that library's own optimizer."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from uavbench.problems import Sphere
from uavbench.problems.interop import as_ioh, as_nevergrad, as_pymoo, unit_to_box


@dataclass(frozen=True)
class HalfInfeasible(Sphere):
    """A sphere that is +inf where x0 > 1: a feasible and an infeasible part of the box."""

    def evaluate(self, X):
        X = np.atleast_2d(X)
        self.calls.append(len(X))
        f = np.sum(X**2, axis=1)
        return np.where(X[:, 0] > 1.0, np.inf, f)

    @property
    def calls(self) -> list:
        if "_calls" not in self.__dict__:
            object.__setattr__(self, "_calls", [])
        return self.__dict__["_calls"]


def _problem() -> HalfInfeasible:
    return HalfInfeasible(dim=4, lower_bound=-3.0, upper_bound=4.0)


def test_pymoo_ga_sees_the_infeasible_part_as_a_constraint():
    pytest.importorskip("pymoo")
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.optimize import minimize

    problem = _problem()
    wrapped = as_pymoo(problem)
    out = wrapped.evaluate(np.array([[0.5, 0, 0, 0], [2.0, 0, 0, 0]]), return_as_dictionary=True)
    assert out["F"][:, 0].tolist() == [0.25, 1e30] and out["G"][:, 0].tolist() == [0.0, 1.0]
    result = minimize(wrapped, GA(pop_size=20), ("n_eval", 80), seed=1, verbose=False)
    assert sum(problem.calls) == 2 + result.algorithm.evaluator.n_eval  # every row counted
    assert max(problem.calls) == 20                                  # a population at once
    assert result.X[0] <= 1.0 and result.G[0] <= 0 and np.isfinite(result.F[0])
    assert result.F[0] == pytest.approx(problem.evaluate(result.X[None, :])[0])


def test_nevergrad_optimizer_minimises_the_penalised_loss():
    ng = pytest.importorskip("nevergrad")
    problem = _problem()
    wrapped = as_nevergrad(problem)
    assert wrapped.loss(np.array([2.0, 0, 0, 0])) == 1e20
    wrapped.parametrization.random_state = np.random.RandomState(0)
    optimizer = ng.optimizers.registry["TwoPointsDE"](parametrization=wrapped.parametrization,
                                                       budget=60)
    best = optimizer.minimize(wrapped.loss).value
    lower, upper = problem.bounds
    assert np.all(best >= lower) and np.all(best <= upper)
    assert wrapped.loss(best) < 1e20 and optimizer.num_tell == 60


def test_ioh_problem_on_the_unit_cube_counts_and_logs_the_best():
    ioh = pytest.importorskip("ioh")
    problem = _problem()
    wrapped = as_ioh(problem, name="uavbench_half_infeasible_test")
    assert wrapped.meta_data.n_variables == 4
    assert wrapped.meta_data.optimization_type == ioh.OptimizationType.MIN
    assert unit_to_box(problem, np.full(4, 0.5)).tolist() == [0.5] * 4
    assert wrapped(np.array([5 / 7, 0.5, 0.5, 0.5])) == 1e30          # x0 = 2: infeasible
    rng = np.random.default_rng(0)
    for _ in range(30):  # random search, the baseline ioh's examples use
        wrapped(rng.random(4))
    assert wrapped.state.evaluations == 31
    best = wrapped.state.current_best
    assert best.y < 1e30
    assert best.y == pytest.approx(problem.evaluate(unit_to_box(problem, best.x)[None])[0])
