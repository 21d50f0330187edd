"""The encodings registry and its plug-in route (``algorithm.encoding=module:ATTR``).

``LINE`` below is a tiny plug-in encoding defined here: each waypoint is an offset (dx, dy)
from the straight start-end line and an altitude z. It is reached by its import path
``uavbench.tests.problems.test_encodings:LINE``, as a user's own module would be.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hydra import compose, initialize_config_dir

from uavbench.algorithms import build_params, get_algorithm
from uavbench.experiments.runner import Budget, run
from uavbench.experiments.sweep import plan, run_specs
from uavbench.paths import configs_dir
from uavbench.problems import build_problem
from uavbench.problems.terrain import make_problem
from uavbench.problems.terrain.encoding import (
    ENCODINGS,
    Cartesian,
    PluginEncoding,
    Spherical,
    get_encoding,
)
from uavbench.problems.terrain.scenario import read_config

HERE = "uavbench.tests.problems.test_encodings"
LINE_PATH = f"{HERE}:LINE"
INSTANCE = "g1-smooth-sparse-k10-0"       # a generated instance, no download


class Line:
    """Waypoint j = the start-end line at t = j / (K + 1) plus (dx, dy); z given (in band)."""

    name = "line"

    def __init__(self, reach: float = 0.2) -> None:
        self.reach = reach

    def dim(self, waypoints: int) -> int:
        return 3 * waypoints

    def bounds(self, scenario):
        r = self.reach * max(scenario.ncols, scenario.nrows)
        lower = np.tile([-r, -r, scenario.z_bounds[0]], scenario.waypoints)
        upper = np.tile([r, r, scenario.z_bounds[1]], scenario.waypoints)
        return lower, upper

    def decode(self, X, scenario):
        k = scenario.waypoints
        t = np.arange(1, k + 1) / (k + 1)
        line = scenario.start[:2] + t[:, None] * (scenario.end[:2] - scenario.start[:2])
        W = X.reshape(X.shape[0], k, 3).copy()
        W[:, :, 0] = np.clip(line[:, 0] + W[:, :, 0], 1.0, scenario.ncols)
        W[:, :, 1] = np.clip(line[:, 1] + W[:, :, 1], 1.0, scenario.nrows)
        n = X.shape[0]
        return np.concatenate([np.broadcast_to(scenario.start, (n, 1, 3)), W,
                               np.broadcast_to(scenario.end, (n, 1, 3))], axis=1)


LINE = Line()


class WrongShape(Line):
    name = "wrong-shape"

    def decode(self, X, scenario):
        return super().decode(X, scenario)[:, 1:]          # the start left out


class MovedStart(Line):
    name = "moved-start"

    def decode(self, X, scenario):
        paths = super().decode(X, scenario).copy()
        paths[:, 0, 0] += 1.0
        return paths


class Impostor(Line):
    name = "cartesian"                                      # a built-in's name


WRONG_SHAPE, MOVED_START, IMPOSTOR = WrongShape(), MovedStart(), Impostor()
NOT_AN_ENCODING = object()


def _terrain(encoding: object, backend: str = "numba"):
    return build_problem({**read_config("e1"), "data_dir": None, "backend": backend},
                         encoding)


# ---- the registry -----------------------------------------------------------------------


@pytest.mark.parametrize("name", sorted(ENCODINGS))
def test_each_builtin_keeps_the_contract_and_decodes_as_the_problem(name):
    problem = _terrain(name)
    entry = get_encoding(name)
    scenario = problem.scenario.on_map(problem.dem.shape, problem.waypoints, "reference")
    assert entry.name == name and entry.dim(problem.waypoints) == problem.dim
    lower, upper = entry.bounds(scenario)
    assert np.array_equal(lower, problem.bounds[0]) and np.array_equal(upper, problem.bounds[1])
    X = np.random.default_rng(0).uniform(lower, upper, (7, problem.dim))
    paths = entry.decode(X, scenario)
    assert paths.shape == (7, problem.waypoints + 2, 3)
    assert np.array_equal(np.stack(problem.paths(X), axis=-1), paths)
    assert isinstance(problem.encoding, Cartesian if name == "cartesian" else Spherical)


def test_spso_keeps_its_spherical_default_and_runs_on_waypoints():
    spso = get_algorithm("spso")
    params = build_params("spso", {"population_size": 20})
    for encoding, bound in (("spherical", Spherical), ("cartesian", Cartesian)):
        problem = _terrain(encoding)
        assert isinstance(problem.encoding, bound)
        result = run(spso, params, problem, Budget(iterations=2),
                     np.random.default_rng(1), max_redraws=0, fused=False)
        assert result.best_x.shape == (problem.dim,) and result.iterations == 2
    text = (configs_dir() / "algorithm" / "spso.yaml").read_text()
    assert "encoding: spherical" in text


# ---- a plug-in by import path --------------------------------------------------------------


def test_a_plugin_by_import_path_prices_its_paths_with_the_same_cost():
    fast, slow = _terrain(LINE_PATH), _terrain(LINE_PATH, backend="numpy")
    assert isinstance(fast.encoding, PluginEncoding) and fast.encoding.name == "line"
    assert fast.row_kernel() is None                   # the compiled loops decline it
    lower, upper = fast.bounds
    X = np.random.default_rng(2).uniform(lower, upper, (64, fast.dim))
    # the compiled cost of the plug-in's paths = the numpy reference of the same paths
    assert np.allclose(fast.evaluate(X), slow.evaluate(X), rtol=1e-12, atol=0.0)
    # and = the Cartesian problem priced on the decoded waypoints
    cartesian = _terrain("cartesian", backend="numpy")
    waypoints = fast.encoding.decode_swarm(X).reshape(64, -1)
    assert np.allclose(fast.evaluate(X), cartesian.evaluate(waypoints), rtol=1e-12, atol=0.0)
    path = fast.decode(X[3])
    assert path.shape == (fast.waypoints + 2, 3)
    assert np.array_equal(path[0], fast.scenario.start)
    assert np.array_equal(path[-1], fast.scenario.end)


@pytest.mark.parametrize("algorithm", ["pso", "de", "spso"])
def test_a_plugin_runs_through_the_runner_on_a_suite_instance(algorithm):
    problem = make_problem(suite=INSTANCE, encoding=LINE_PATH)
    params = build_params(algorithm, {"population_size": 12})
    result = run(get_algorithm(algorithm), params, problem, Budget(evaluations=120),
                 np.random.default_rng(3), max_redraws=0)
    assert result.evaluations >= 120
    assert result.best_f == problem.evaluate(result.best_x[None, :])[0]
    again = run(get_algorithm(algorithm), params, problem, Budget(evaluations=120),
                np.random.default_rng(3), max_redraws=0)
    assert again.best_f == result.best_f              # same seed, same numbers


@pytest.mark.parametrize("value, message", [
    ("polar", r"problem 'e1': encoding \(algorithm.encoding\): unknown encoding 'polar'; "
              r"expected one of "
              r"\['cartesian', 'spherical'\] or an import path"),
    ("no_such_module_h6:LINE", r"module 'no_such_module_h6' does not import "
                               r"\(ModuleNotFoundError"),
    (f"{HERE}:NOWHERE", r"has no attribute 'NOWHERE'"),
    (f"{HERE}:NOT_AN_ENCODING", r"object object is not an encoding \(it lacks dim, bounds, "
                                r"decode, name\); the contract: name: str, dim\(K\)"),
    (f"{HERE}:IMPOSTOR", r"may not take the built-in name 'cartesian'"),
    (f"{HERE}:WRONG_SHAPE", r"must return an array of shape \(N, K \+ 2, 3\) = \(3, 12, 3\), "
                            r"got \(3, 11, 3\)"),
    (f"{HERE}:MOVED_START", r"the scenario's start as row 0"),
    (f"{HERE}", r"unknown encoding"),
    (3, r"int object is not an encoding"),
])
def test_a_bad_encoding_is_refused_in_one_line(value, message):
    with pytest.raises(ValueError, match=message) as caught:
        _terrain(value)
    assert "\n" not in str(caught.value)


def test_an_encoding_object_is_accepted_as_it_is():
    problem = make_problem(suite=INSTANCE, encoding=Line(reach=0.05))
    r = 0.05 * max(problem.dem.shape)
    assert problem.bounds[1][0] == pytest.approx(r)


# ---- through the sweep: a variant named by the encoding, two workers -------------------------


def _variant(name: str, encoding: str) -> str:
    return (f"sweep.variants={{{name}: ['algorithm.encoding={encoding}', "
            f"'algorithm.params.population_size=10']}}")


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
def test_a_plugin_encoding_runs_in_a_two_worker_sweep(tmp_path):
    from uavbench.experiments import store

    overrides = [f"results_dir={tmp_path}", "experiment=suite_smoke",
                 "++replace_sweep.algorithms=[pso]", "++replace_sweep.problems=[e1]",
                 "++replace_sweep.seeds=[0,1]",
                 "++replace_sweep.variants={line: ['algorithm.encoding=" + LINE_PATH
                 + "', 'algorithm.params.population_size=10']}", "budget.evaluations=40"]
    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        specs = plan(compose("config", overrides=overrides), overrides)
    assert [(s["variant"], s["encoding"], s["seed"]) for s in specs] == \
        [("line", LINE_PATH, 0), ("line", LINE_PATH, 1)]
    assert run_specs(specs, n_jobs=2, progress=False) == []
    runs, curves = store.collect(tmp_path / "suite_smoke")
    assert len(runs) == 2 and set(runs["variant"]) == {"line"} and len(curves) > 0
    problem = _terrain(LINE_PATH)
    for _, row in runs.iterrows():  # what is stored costs what it says, on the plug-in
        x = np.asarray(json.loads(row["best_x"]))
        assert problem.evaluate(x[None, :])[0] == row["best_f"]
        assert np.array_equal(np.asarray(json.loads(row["path"])), problem.decode(x))


@pytest.mark.slow
def test_the_sweep_cli_runs_a_plugin_encoding_with_two_workers(tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    done = subprocess.run(
        [sys.executable, "-m", "uavbench", "sweep", "experiment=suite_smoke",
         "sweep.algorithms=[pso]", f"sweep.problems=[{INSTANCE}]", "sweep.seeds=[0,1]",
         _variant("line", LINE_PATH), "budget.evaluations=60", "n_jobs=2", "progress=false",
         f"results_dir={tmp_path}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    import pandas as pd

    runs = pd.read_parquet(Path(tmp_path) / "suite_smoke" / "runs.parquet")
    assert len(runs) == 2 and set(runs["variant"]) == {"line"}
    bad = subprocess.run(
        [sys.executable, "-m", "uavbench", "sweep", "experiment=suite_smoke",
         _variant("nope", f"{HERE}:NOWHERE"), "dry_run=true", f"results_dir={tmp_path}"],
        cwd=tmp_path, env=env, capture_output=True, text=True, timeout=600)
    assert bad.returncode == 2 and "has no attribute 'NOWHERE'" in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1
