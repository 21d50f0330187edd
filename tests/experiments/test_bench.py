"""The bench's per-algorithm section (``uavbench bench``): what it prints can be trusted."""

from __future__ import annotations

import numpy as np

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.bench.protocol import cost_alone, registry, scenario_problem
from uavbench.experiments.runner import Budget


def test_every_algorithm_gets_a_row_with_ask_and_tells_numbers(capsys):
    problem, _ = scenario_problem("e1", None)
    registry(problem, Budget(iterations=2), None)
    out = capsys.readouterr().out
    for algorithm in ALGORITHMS.values():
        assert f"  {algorithm.label} " in out
    assert "DIFFERENT" not in out  # every fused loop reproduced ask/tell's run


def test_cost_alone_scales_the_priced_rows_to_the_counted_evaluations():
    problem, _ = scenario_problem("e1", None)
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds
    swarms = [lower + (upper - lower) * rng.random((200, problem.dim)) for _ in range(3)]
    problem.evaluate(swarms[0])  # compiled
    all_rows = min(cost_alone(problem, swarms, 600) for _ in range(3))
    half = min(cost_alone(problem, swarms, 300) for _ in range(3))
    assert 0.0 < half < all_rows
