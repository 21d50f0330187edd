"""The fused loops (``uavbench.fused``) against the generic ask -> evaluate -> tell loop,
bit for bit: the kernels tier (``-m kernels``)."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS, build_params
from uavbench.experiments import runner
from uavbench.experiments.runner import Budget, run
from uavbench.fused import FUSED, fused_loop
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

pytestmark = pytest.mark.kernels

ENTRIES = sorted({algorithm for algorithm, kind in FUSED if kind == "terrain"})
READINGS = {"pso": ({}, {"gbest_update": "asynchronous", "boundary": "mirror"}),
            "spso": ({}, {"gbest_update": "synchronous", "boundary": "clip"}),
            "de": ({}, {"selection": "non_strict"}),
            "acvdepso": ({}, {"boundary": "mirror", "de_crossover": 0.3, "cauchy_scale": 2.0}),
            "ga": ({}, {"selection": "random", "mutation_rate": 0.25, "extra_range": 0.1}),
            "fwlpso": ({}, {"boundary": "mirror", "elite_pool": "finite", "elite_count": 7,
                            "weiszfeld_start": "previous"}),
            "llso": ({"level_pool": [4, 6, 8, 10, 20]}, {"level_pool": [2, 3, 30],
                                                         "harmonised": True}),
            "tpcso": ({}, {"split": "resplit", "harmonised": True, "phase2_exemplar": "top_q_mean",
                           "population_size": 61})}
CASES = [(key, encoding, cost, fields) for key in ENTRIES
         for encoding in ("cartesian", "spherical") for cost in ("spso", "paper")
         for fields in READINGS[key]]


def _problem(encoding: str, cost: str):
    return build_problem({**read_config("e1"), "data_dir": None, "encoding": encoding,
                          "cost": cost})


def _pair(key, params, problem, budget, seed=3):
    out = []
    for fused in (False, True):
        rng = np.random.default_rng(seed)
        result = run(ALGORITHMS[key], params, problem, budget, rng, max_redraws=1000,
                     fused=fused)
        out.append((result, rng.bit_generator.state))
    return out


def _same(a, b):
    (told, told_rng), (looped, looped_rng) = a, b
    assert looped.best_f == told.best_f
    assert np.array_equal(looped.best_x, told.best_x)
    assert looped.trace["best"].tolist() == told.trace["best"].tolist()
    assert looped.trace["evaluations"].tolist() == told.trace["evaluations"].tolist()
    assert looped.evaluations == told.evaluations
    assert looped.evaluations_discarded == 0
    assert looped_rng == told_rng  # the same draws, to the last


@pytest.mark.parametrize(("key", "encoding", "cost", "fields"), CASES)
def test_a_fused_run_is_the_generic_run(key, encoding, cost, fields):
    problem = _problem(encoding, cost)
    assert fused_loop(key, problem) is not None
    params = build_params(key, {"population_size": 60, **fields})
    _same(*_pair(key, params, problem, Budget(iterations=25)))


@pytest.mark.parametrize("key", ENTRIES)
def test_an_evaluation_budget_stops_at_the_same_iteration(key):
    problem = _problem("spherical", "spso")
    params = build_params(key, {"population_size": 40, **READINGS[key][0]})
    _same(*_pair(key, params, problem, Budget(iterations=None, evaluations=1_234)))


def test_every_entry_has_its_readings_here():
    assert set(READINGS) == set(ENTRIES)


def test_the_generational_reading_declines_the_loop():
    problem = _problem("cartesian", "spso")
    params = build_params("de", {"population_size": 30, "replacement": "generational"})
    _same(*_pair("de", params, problem, Budget(iterations=8)))


def test_long_runs_go_through_the_loop_in_chunks(monkeypatch):
    monkeypatch.setattr(runner, "FUSED_CHUNK", 4)
    problem = _problem("spherical", "spso")
    _same(*_pair("spso", build_params("spso", {"population_size": 30}), problem,
                 Budget(iterations=11)))
