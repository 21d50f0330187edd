"""The bench's per-algorithm section (``uavbench bench``): what it prints can be trusted."""

from __future__ import annotations

import numpy as np

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.bench.protocol import (
    clock_hz,
    cost_alone,
    draw_time,
    registry,
    scenario_problem,
)
from uavbench.experiments.runner import Budget


def test_every_algorithm_gets_a_row_with_ask_and_tells_numbers(capsys):
    problem, _ = scenario_problem("e1", None)
    registry(problem, Budget(iterations=2), None)
    out = capsys.readouterr().out
    for algorithm in ALGORITHMS.values():
        assert f"  {algorithm.label} " in out
    assert "DIFFERENT" not in out  # every compiled sweep reproduced ask/tell's run
    assert "cycles of the" in out and "GHz" in out


def test_the_clock_is_a_cores_and_the_fill_takes_cycles_not_fractions_of_one():
    # a chain the compiler could fold or overlap would show an impossible clock
    hz = clock_hz(2_000_000)
    assert 0.5e9 < hz < 7e9
    cycles = draw_time(3000) * hz  # a double needs a 128-bit multiply-add at least
    assert 1.0 < cycles < 100.0


def test_cost_alone_scales_the_priced_rows_to_the_counted_evaluations():
    problem, _ = scenario_problem("e1", None)
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds
    swarms = [lower + (upper - lower) * rng.random((200, problem.dim)) for _ in range(3)]
    problem.evaluate(swarms[0])  # compiled
    all_rows = min(cost_alone(problem, swarms, 600) for _ in range(3))
    half = min(cost_alone(problem, swarms, 300) for _ in range(3))
    assert 0.0 < half < all_rows
