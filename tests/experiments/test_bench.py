"""The bench's per-algorithm section (``uavbench bench``): what it prints can be trusted."""

from __future__ import annotations

import numpy as np
import pytest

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


def test_iteration_swarms_split_the_counted_rows_by_iteration():
    from uavbench.experiments.bench.suite import iteration_swarms

    batches = [np.zeros((6, 2)), np.ones((2, 2)), np.full((4, 2), 2.0), np.full((3, 2), 3.0)]
    # a first population of 6, then iterations of 6 rows asked in batches of 2 + 4, and 3
    swarms = iteration_swarms(batches, {"evaluations": [6, 12, 15]})
    assert [s.shape[0] for s in swarms] == [6, 6, 3]
    assert swarms[1][:2].tolist() == [[1.0, 1.0]] * 2 and swarms[1][2:].tolist() == [[2.0, 2.0]] * 4
    # rows the trace does not count (discarded, redrawn): priced as they were asked
    assert iteration_swarms(batches, {"evaluations": [6, 12]}) == batches


def test_suite_options_are_refused_in_one_line(capsys):
    from uavbench.experiments.bench.protocol import main

    for argv in (["--suite", "--suite-instances", "7"], ["--suite", "--suite-seeds", "0"],
                 ["--suite", "--suite-sections", "ax"]):
        with pytest.raises(SystemExit) as stop:
            main(argv)
        assert stop.value.code == 2
        err = capsys.readouterr().err.strip()
        assert err.startswith("uavbench bench: error: bench --suite-") and "\n" not in err


@pytest.mark.slow  # a cold sweep compiles every kernel it runs: minutes on a busy machine
def test_bench_suite_prints_its_four_sections_at_a_tiny_size(tmp_path):
    import subprocess
    import sys

    args = [sys.executable, "-m", "uavbench.experiments.bench", "--suite",
            "--suite-instances", "1", "--suite-seeds", "1", "--suite-evaluations", "300",
            "--suite-algorithms", "pso"]
    out = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=1200)
    assert out.returncode == 0, out.stderr[-3000:]
    text = out.stdout
    for heading in ("(a) run wall against its evaluations' cost alone",
                    "(b) the native CMA-ES against pycma's",
                    "(c) cold and warm start of `uavbench sweep experiment=suite_smoke`",
                    "(d) the store's work per run"):
        assert heading in text, text
    assert "  PSO " in text and "  CMA-ES " in text and "DIFFERENT" not in text
    assert "cold / warm: x" in text and "write_run (curve.parquet" in text
    assert "specs.execute beyond the run" in text


def test_bench_suite_prints_only_the_sections_asked(tmp_path):
    import subprocess
    import sys

    args = [sys.executable, "-m", "uavbench.experiments.bench", "--suite",
            "--suite-instances", "1", "--suite-seeds", "1", "--suite-evaluations", "200",
            "--suite-algorithms", "pso", "--suite-sections", "a"]
    out = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "(a) run wall against its evaluations' cost alone" in out.stdout
    assert "  PSO " in out.stdout and "  CMA-ES " not in out.stdout
    for heading in ("(b) the native", "(c) cold and warm", "(d) the store's"):
        assert heading not in out.stdout
