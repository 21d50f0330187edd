"""Determinism tier: same seed, same history bit for bit, in this process or a worker."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import replace

import pytest
from joblib import Parallel, delayed

from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.runner import Budget, run
from uavbench.experiments.seeding import run_rng
from uavbench.problems import Rastrigin
from uavbench.testing import check_algorithm

KEYS = sorted(ALGORITHMS)


def _history(key: str, seed: int) -> tuple[list[float], list[float]]:
    algorithm = ALGORITHMS[key]
    params = replace(algorithm.Params(), population_size=100)
    result = run(algorithm, params, Rastrigin(dim=6), Budget(iterations=10),
                 run_rng(seed, key, "rastrigin"))
    return result.curve["best"].tolist(), result.best_x.tolist()


@pytest.mark.parametrize("key", KEYS)
def test_same_seed_same_history_different_seed_differs_no_global_state(key):
    """The kit's determinism rules: same seed, same history bit for bit; another seed,
    another run; neither numpy's nor ``random``'s global state is read or changed."""
    rules = ["same seed same history", "different seeds differ", "no global random state"]
    assert check_algorithm(ALGORITHMS[key], replace(ALGORITHMS[key].Params(),
                                                    population_size=100),
                           rules=rules) == ["interface", *rules]
    assert _history(key, 0) == _history(key, 0)  # and on Rastrigin, through run_rng


def test_a_worker_process_gives_the_same_numbers():
    jobs = [(key, 5) for key in KEYS]
    here = [_history(*job) for job in jobs]
    there = Parallel(n_jobs=2, backend="loky")(delayed(_history)(*job) for job in jobs)
    assert here == there


def test_run_generator_is_keyed_by_the_triple():
    def draw(*triple):
        return run_rng(*triple).random(3).tolist()

    assert draw(0, "pso", "s1") == draw(0, "pso", "s1")
    assert draw(0, "pso", "s1") != draw(0, "pso", "s2")
    assert draw(0, "pso", "s1") != draw(0, "fwlpso", "s1")
    assert draw(0, "pso", "s1") != draw(1, "pso", "s1")
    # a stable hash: equal across processes whatever Python's hash salt
    code = "from uavbench.experiments.seeding import stable_hash; print(stable_hash('pso'))"
    outs = {subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           env={**os.environ, "PYTHONHASHSEED": salt}, check=True).stdout
            for salt in ("1", "2")}
    assert len(outs) == 1
    with pytest.raises(ValueError, match="seed"):
        run_rng(-1, "pso", "s1")
