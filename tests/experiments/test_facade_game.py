"""The façade game: the Gauss-Seidel sweep (Algorithm 3), the certificate, runs and figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

import uavbench.experiments.facade.game as game
from uavbench.algorithms import ALGORITHMS
from uavbench.experiments.facade.certificate import CertificateSettings, certify, epsilon
from uavbench.experiments.facade.files import RESULT_FILES, read_result
from uavbench.experiments.facade.game import GameSettings, make_params, reevaluate_bests, solve_game
from uavbench.experiments.facade.run import run_facade
from uavbench.paper_figures import facade as figures
from uavbench.problems.facade import FacadeScene, initial_paths

CONFIGS = Path(__file__).resolve().parents[2] / "configs"
FWLPSO = ALGORITHMS["fwlpso"]
TINY = {"population_size": 20, "elite_count": 2}
# the certificate's pass mark: no unilateral deviation better by more than 10 % of J_m.
# Measured at the paper's settings (FWL-PSO, N = 500, T = 150), seeds 0-5: the largest
# epsilon_m / J_m per seed was 1.6, 1.9, 3.1, 8.3, 7.9, 3.6 %; at N = 20, T = 3 it is 30-45 %.
TOLERANCE = 0.10


def tiny_game(seed: int = 0, **settings) -> game.GameResult:
    return solve_game(FacadeScene(), FWLPSO, make_params(FWLPSO, TINY),
                      GameSettings(**{"iterations": 3, **settings}), seed)


# ---- the sweep ----------------------------------------------------------------------------


def test_the_sweep_is_gauss_seidel_against_the_rivals_current_bests(monkeypatch):
    calls = []
    original = game.iterate

    def spy(algorithm, params, state, problem, rng, counter):
        state = original(algorithm, params, state, problem, rng, counter)
        calls.append((problem.player, problem.rivals.copy(),
                      np.asarray(algorithm.best(state)[0]).reshape(-1, 3)))
        return state

    monkeypatch.setattr(game, "iterate", spy)
    result = tiny_game(seed=4)
    assert [c[0] for c in calls] == [0, 1, 2] * 3          # for t: for m
    # replay: the bests after initialisation, then each UAV's best after its iteration
    first = result.curve[result.curve.iteration == 0]
    assert len(first) == 3
    latest = {m: None for m in range(3)}
    for player, rivals, best in calls:
        for slot, m in enumerate(r for r in range(3) if r != player):
            if latest[m] is not None:   # UAV m already moved: the player sees its new best
                np.testing.assert_array_equal(rivals[slot], latest[m])
        latest[player] = best
    np.testing.assert_array_equal(result.waypoints, np.stack([latest[m] for m in range(3)]))


def test_same_seed_same_game_and_different_seeds_differ():
    a, b, c = tiny_game(seed=2), tiny_game(seed=2), tiny_game(seed=3)
    pd.testing.assert_frame_equal(a.curve, b.curve)
    np.testing.assert_array_equal(a.paths, b.paths)
    assert not np.array_equal(a.paths, c.paths)


def test_curve_and_evaluation_counts():
    result = tiny_game()
    assert list(result.curve.columns) == ["iteration", "uav", "evaluations", "best", "profile"]
    assert len(result.curve) == 3 * 4                      # (T + 1) x M rows
    np.testing.assert_array_equal(result.evaluations, [20 * 4] * 3)   # N (T + 1) per UAV
    refreshed = tiny_game(reevaluate_bests=True)
    np.testing.assert_array_equal(refreshed.evaluations, [20 * 4 + 20 * 3] * 3)
    assert result.paths.shape == (3, 11, 3)
    np.testing.assert_array_equal(result.paths[:, 0], FacadeScene().start_array)
    for _, best in result.curve.groupby("uav")["best"]:    # a stored best never rises
        values = best.to_numpy()
        assert (values[1:] <= values[:-1]).all()


def test_reevaluated_bests_are_never_stale():
    # the last UAV moves last in a sweep: with re-evaluation its stored best is its profile
    # cost exactly; with the paper's literal rule it can be stale (seed 1, measured)
    def stale(result):
        c = result.curve[(result.curve.uav == 3) & (result.curve.iteration > 0)]
        return float((c["best"] - c["profile"]).abs().max())
    assert stale(tiny_game(seed=1, reevaluate_bests=True)) == 0.0
    assert stale(tiny_game(seed=1)) > 1.0


def test_reevaluation_needs_personal_bests():
    with pytest.raises(ValueError, match="game.reevaluate_bests: supported for the PSO family"):
        reevaluate_bests(ALGORITHMS["de"], None, object(), None, None)


def test_the_rival_initialisation_is_a_named_choice(monkeypatch):
    s = FacadeScene()
    line, hover = initial_paths(s, "straight_line"), initial_paths(s, "start")
    np.testing.assert_allclose(line[0, 0], [10, 1 + 98 / 10, 5])
    np.testing.assert_array_equal(hover[2], np.tile(s.starts[2], (9, 1)))
    seen = {}
    original = game.start

    def spy(algorithm, params, problem, rng, counter):
        seen[problem.player] = problem.rivals.copy()
        return original(algorithm, params, problem, rng, counter)

    monkeypatch.setattr(game, "start", spy)
    for choice, paths in (("start", hover), ("straight_line", line)):
        tiny_game(rival_init=choice)
        for m in range(3):   # every swarm is initialised against the chosen rivals
            np.testing.assert_array_equal(seen[m], np.delete(paths, m, axis=0))
    with pytest.raises(ValueError, match=r"game.rival_init: expected one of \['straight_line'"):
        GameSettings(rival_init="random")


@pytest.mark.parametrize("name", sorted(ALGORITHMS))
def test_every_registered_algorithm_plays(name):
    algorithm = ALGORITHMS[name]
    result = solve_game(FacadeScene(), algorithm, make_params(algorithm, {"population_size": 100}),
                        GameSettings(iterations=2), 0)
    assert result.paths.shape == (3, 11, 3) and (result.evaluations >= 100).all()
    assert len(result.curve) == 3 * 3
    lower, upper = FacadeScene().waypoint_bounds()
    assert ((result.best_x >= lower) & (result.best_x <= upper)).all()


# ---- the certificate ----------------------------------------------------------------------


def test_at_a_tiny_budget_the_certificate_finds_a_better_deviation():
    result = tiny_game(seed=0)
    cert = certify(FacadeScene(), FWLPSO, make_params(FWLPSO, TINY), result.waypoints, 3,
                   CertificateSettings(polish_evaluations=400), seed=0)
    table = cert.table
    np.testing.assert_allclose(table["final"], result.costs)
    assert (table["best_response"] <= table["final"]).all() and (table["epsilon"] >= 0).all()
    assert (table["epsilon"] > TOLERANCE * table["final"]).any()   # the check can fail
    assert cert.best_responses.shape == (3, 11, 3)


@pytest.mark.slow
def test_at_the_paper_settings_no_uav_gains_more_than_the_tolerance():
    # N = 500, T = 150, M = 3 (Table 1, §4.2); seed 0 measured epsilon 0.54, 2.03, 2.74 on
    # J_m 170.2, 168.4, 167.4 (1.6 % at most); the tolerance is 10 % of J_m
    scene, params = FacadeScene(), make_params(FWLPSO)
    result = solve_game(scene, FWLPSO, params, GameSettings(), seed=0)
    table = certify(scene, FWLPSO, params, result.waypoints, 150, CertificateSettings(),
                    seed=0).table
    assert np.isfinite(table["final"]).all()
    assert (table["epsilon"] >= 0).all()
    assert (table["epsilon"] <= TOLERANCE * table["final"]).all(), table.to_string()


def test_epsilon_clips_float_noise_only():
    assert epsilon(100.0, 100.0 + 1e-8, 1e-9) == 0.0      # within 1e-9 x 100: noise
    assert epsilon(100.0, 100.001, 1e-9) == pytest.approx(-0.001)  # kept: not noise
    assert epsilon(100.0, 90.0, 1e-9) == 10.0
    assert epsilon(math.inf, 90.0, 1e-9) == math.inf
    assert epsilon(math.inf, math.inf, 1e-9) == 0.0


def test_bad_game_and_certificate_settings_are_refused():
    with pytest.raises(ValueError, match="game.iterations"):
        GameSettings(iterations=-1)
    with pytest.raises(ValueError, match="game.reevaluate_bests: expected true or false"):
        GameSettings(reevaluate_bests="yes")
    with pytest.raises(ValueError, match=r"certificate.polish_method: expected one of"):
        CertificateSettings(polish_method="bfgs")
    with pytest.raises(ValueError, match=r"game: unknown field\(s\) \['iteration'\]"):
        GameSettings.from_config({"iteration": 3})
    with pytest.raises(ValueError, match=r"algorithm.fwlpso: unknown field\(s\) \['swarm'\]"):
        make_params(FWLPSO, {"swarm": 3})


# ---- a run, its files, its figures --------------------------------------------------------


def game_config(**changes) -> dict:
    config = yaml.safe_load((CONFIGS / "game" / "default.yaml").read_text())
    config["certificate"]["polish_evaluations"] = 200
    config.update(iterations=3, **changes)
    return config


def problem_config() -> dict:
    return yaml.safe_load((CONFIGS / "problem" / "facade.yaml").read_text())


@pytest.fixture(scope="module")
def result_dirs(tmp_path_factory) -> list[Path]:
    dirs = []
    for seed in (0, 1):
        result = run_facade(problem_config(), "fwlpso", TINY, game_config(), seed)
        directory = tmp_path_factory.mktemp(f"facade_seed{seed}")
        result.write(directory)
        dirs.append(directory)
    return dirs


def test_the_default_game_config_states_the_code_defaults():
    from hydra import compose, initialize_config_dir
    from omegaconf import OmegaConf

    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose("config", overrides=["experiment=facade"])
    config = OmegaConf.to_container(cfg.game, resolve=True)   # iterations: the run's budget
    certificate = config.pop("certificate")
    assert GameSettings.from_config(config) == GameSettings()
    assert CertificateSettings.from_config(certificate) == CertificateSettings()


def test_a_run_writes_its_files_and_its_summary_row(result_dirs):
    files = read_result(result_dirs[0])
    assert sorted(p.name for p in result_dirs[0].iterdir()) == sorted(RESULT_FILES)
    paths = files["paths"]
    assert list(paths.columns) == ["uav", "k", "x", "y", "z"] and len(paths) == 3 * 11
    assert paths.loc[(paths.uav == 2) & (paths.k == 10), ["x", "y", "z"]].to_numpy().tolist() \
        == [[10.0, 99.0, 15.0]]
    assert set(files["curve"].columns) >= {"iteration", "uav", "best"}
    terms = files["terms"]
    assert set(terms["term"]) >= {"travel", "safety", "altitude", "smoothness", "coverage",
                                  "overlap", "collisions", "single", "cooperative", "total"}
    cert = files["certificate"]
    assert list(cert.columns[:2]) == ["uav", "final"] and "epsilon" in cert.columns
    row = files["summary"]["summary"]
    for key in ("best_f", "J_uav1", "J_uav3", "epsilon_uav1", "epsilon_uav3", "evaluations",
                "iterations", "wall_time"):
        assert key in row
    totals = terms[terms.term == "total"].sort_values("uav")["value"].to_numpy()
    np.testing.assert_allclose(totals, cert["final"])
    if np.isfinite(totals).all():
        assert row["best_f"] == pytest.approx(totals.sum())
    assert row["evaluations"] == 3 * 20 * 4 and row["iterations"] == 3


def test_write_needs_an_existing_empty_directory(tmp_path):
    result = run_facade(problem_config(), "fwlpso", TINY, game_config(certificate=None), 0)
    assert math.isnan(result.summary_row()["epsilon_uav1"])
    with pytest.raises(ValueError, match="not an existing directory"):
        result.write(tmp_path / "missing")
    (tmp_path / "stray.txt").write_text("x")
    with pytest.raises(ValueError, match="not empty"):
        result.write(tmp_path)


def test_the_json_files_are_strict_json(result_dirs):
    for name in ("facade.json", "summary.json"):
        text = (result_dirs[0] / name).read_text()
        assert "Infinity" not in text and "NaN" not in text
    facade = json.loads((result_dirs[0] / "facade.json").read_text())
    assert FacadeScene.from_config(facade["scene"]) == FacadeScene()
    summary = json.loads((result_dirs[0] / "summary.json").read_text())
    assert summary["seed"] == 0 and summary["iterations"] == 3 and "J_uav2" in summary


def test_the_figures_are_drawn(result_dirs, tmp_path):
    written = [figures.fig6_paths(result_dirs[0], tmp_path),
               figures.fig7_convergence(result_dirs[0], tmp_path),
               figures.fig8_histograms(result_dirs, tmp_path),
               figures.epsilon_plot(result_dirs, tmp_path)]
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 5000
    figures.main([str(d) for d in result_dirs] + ["--out", str(tmp_path / "cli")])
    assert len(list((tmp_path / "cli").glob("*.png"))) == 4
