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
                           "population_size": 61}),
            "lshade": ({}, {"archive_rate": 1.4, "memory_size": 2, "p_best": 0.3}),
            "jso": ({}, {"p_direction": "increasing", "archive_rate": 2.0})}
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


@pytest.mark.parametrize("key", ["spso", "acvdepso", "de", "ga"])
def test_runs_in_odd_chunks_keep_each_loop_exact(monkeypatch, key):
    # 3 iterations a call: ACVDEPSO's PSO / DE parity carries over from one call to the next
    monkeypatch.setattr(runner, "FUSED_CHUNK", 3)
    problem = _problem("cartesian", "paper")
    _same(*_pair(key, build_params(key, {"population_size": 36}), problem,
                 Budget(iterations=10)))


@pytest.mark.parametrize(("n", "dim"), [(4, 3), (37, 30), (500, 60)])
def test_compiled_de_draws_are_draw_generation(n, dim):
    from uavbench.algorithms import de
    from uavbench.fused.terrain import de_draws

    params = build_params("de", {"population_size": n, "crossover_rate": 0.3})
    ours, numpys = np.random.default_rng(11), np.random.default_rng(11)
    found = (np.empty((n, 3), dtype=np.int64), np.empty((n, dim)),
             np.empty((n, dim), dtype=bool))
    de_draws(ours, *found, params.scale_min, params.scale_max - params.scale_min,
             params.crossover_rate)
    for got, expected in zip(found, de.draw_generation(params, n, dim, numpys), strict=True):
        assert np.array_equal(got, expected)
    assert ours.bit_generator.state == numpys.bit_generator.state


@pytest.mark.parametrize("costs", [(1.0, 2.0, 3.0, np.inf), (np.inf,)])
def test_the_ga_merge_is_the_stable_truncation(costs):
    from uavbench.algorithms import ga
    from uavbench.fused.terrain_ga import _truncate

    rng = np.random.default_rng(5)
    fitness = np.sort(rng.choice(costs, 40))          # ties everywhere, the parents sorted
    f_new = rng.choice((*costs, 0.5), 25)
    X, Y = rng.random((40, 3)), rng.random((25, 3))
    X_keep, f_keep, worst = ga.truncate(X, fitness, Y, f_new)
    found_X, found_f = np.empty_like(X), np.empty(40)
    assert _truncate(X, fitness, Y, f_new, found_X, found_f) == worst
    assert np.array_equal(found_X, X_keep) and np.array_equal(found_f, f_keep)


def test_tournament_selection_declines_the_ga_loop():
    from uavbench.experiments.runner import Counter, start
    from uavbench.fused.terrain_ga import ga_iterations

    problem = _problem("cartesian", "spso")
    params = build_params("ga", {"population_size": 30, "selection": "tournament"})
    state = start(ALGORITHMS["ga"], params, problem, np.random.default_rng(0), Counter())
    assert ga_iterations(params, state, np.random.default_rng(0), problem, 3, None) is None
    _same(*_pair("ga", params, problem, Budget(iterations=6)))


@pytest.mark.parametrize("m", [0, 1, 2, 3, 7, 33, 500])
def test_the_ga_loops_sort_is_the_stable_sort(m):
    from uavbench.fused.terrain_ga import _stable_order

    f = np.random.default_rng(m).choice([0.5, 1.0, np.inf], m)  # ties and infinite costs
    assert np.array_equal(_stable_order(f), np.argsort(f, kind="stable"))
