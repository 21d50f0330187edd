"""Config tier: every config composes, agrees with the code, and every experiment runs tiny."""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path

import pytest
import yaml
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uavbench.algorithms import ALGORITHMS
from uavbench.algorithms.plugins import register_configs
from uavbench.experiments.grid import check_grid, expand_seeds
from uavbench.experiments.multirun import check_sweeper_params
from uavbench.experiments.runner import Budget, with_horizon
from uavbench.experiments.sensitivity import variants as sensitivity_variants
from uavbench.experiments.sweep import plan, run_specs
from uavbench.paths import configs_dir
from uavbench.problems.terrain.suite import needs_download, suite

CONFIGS = configs_dir()
ROOT = Path(__file__).resolve().parents[2]
EXPERIMENTS = sorted(p.stem for p in (CONFIGS / "experiment").glob("*.yaml"))
# the grids whose planning composes 30 cells and more (5-20 s each on 2 cores): the slow tier
LARGE = {"equal_fe", "sensitivity_sobol", "smoke", "suite", "table2", "table2_embedded",
         "table2_spherical"}
PLANNED = [pytest.param(name, marks=pytest.mark.slow) if name in LARGE else name
           for name in EXPERIMENTS]


def _compose(overrides: list[str], hydra: bool = False):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        return compose("config", overrides=overrides, return_hydra_config=hydra)


def test_every_algorithm_config_names_a_registry_key():
    """A yaml is optional (a key without one composes from its Params defaults)."""
    files = {p.stem for p in (CONFIGS / "algorithm").glob("*.yaml")}
    assert files <= set(ALGORITHMS)


@pytest.mark.parametrize("key", sorted(ALGORITHMS))
def test_algorithm_config_states_the_code_defaults(key):
    register_configs()  # the ConfigStore node of a key without a yaml
    cfg = _compose([f"algorithm={key}"])
    config = OmegaConf.to_container(cfg.algorithm, resolve=True)
    assert config["name"] == key
    # the horizon fields as the runner fills them from the config's budget (with_horizon)
    budget = Budget(**OmegaConf.to_container(cfg.budget, resolve=True))
    defaults = dataclasses.asdict(with_horizon(ALGORITHMS[key].Params(), budget))
    listed = {k: list(v) if isinstance(v, tuple) else v for k, v in defaults.items()}
    assert config["params"] == listed


@pytest.mark.parametrize("experiment", EXPERIMENTS)
def test_every_experiment_composes(experiment):
    cfg = _compose([f"experiment={experiment}"], hydra=True)
    check_grid(OmegaConf.to_container(cfg.sweep, resolve=True))
    check_sweeper_params(cfg)  # run -m: its jobs are the sweep section's cells, nothing else


@pytest.mark.parametrize("experiment", PLANNED)
def test_every_experiment_composes_and_plans(experiment):
    cfg = _compose([f"experiment={experiment}"], hydra=True)
    sweep = OmegaConf.to_container(cfg.sweep, resolve=True)
    check_grid(sweep)
    swept = cfg.hydra.sweeper.params
    if swept:  # Hydra multirun cells name the same grid as the sweep section
        assert swept["algorithm"].split(",") == sweep["algorithms"]
        assert swept["problem"].split(",") == sweep["problems"]
    # planning builds each cell's problem once (a missing DEM is refused before any run)
    data = os.environ.get("UAVBENCH_TEST_DATA") or str(ROOT.parent / "shared" / "data")
    christmas = {"s1", "s2", "s3", "s4"} | {i.name for i in suite() if needs_download(i)}
    if set(sweep["problems"]) & christmas and not Path(data).is_dir():
        pytest.skip("the Christmas Island DEMs are needed to plan this experiment")
    overrides = [f"experiment={experiment}", f"data_dir={data}"]
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        specs = plan(cfg, overrides)
    raw = yaml.safe_load((CONFIGS / "experiment" / f"{experiment}.yaml").read_text())
    variants = set(raw["sweep"].get("variants") or {"default": []})
    if "sensitivity" in raw:  # a sample design: one variant per point (experiments.sensitivity)
        variants = set(sensitivity_variants(cfg, sweep["algorithms"]))
    assert {s["variant"] for s in specs} == variants   # the experiment's own, nothing merged in
    # every cell of the grid once per seed the experiment names: no cell or seed lost or doubled
    seeds = expand_seeds(sweep["seeds"])
    grid = {(s["algorithm"], s["problem"]["name"], s["variant"], s["seed"]) for s in specs}
    assert len(grid) == len(specs)
    assert {s["seed"] for s in specs} == set(seeds)
    cells = len(sweep["algorithms"]) * len(sweep["problems"]) * len(variants)
    assert len(specs) == cells * len(seeds)


def test_the_slurm_launcher_composes():
    cfg = _compose(["experiment=table2", "hydra/launcher=slurm"], hydra=True)
    assert cfg.hydra.launcher.timeout_min > 0
    assert "submitit" in cfg.hydra.launcher._target_.lower()


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
def test_smoke_experiment_runs_end_to_end(tmp_path):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        overrides = ["experiment=smoke", f"results_dir={tmp_path}"]
        specs = plan(compose("config", overrides=overrides), overrides)
    listed = yaml.safe_load((CONFIGS / "experiment" / "smoke.yaml").read_text())["sweep"]
    algorithms = set(listed["algorithms"])  # the yaml's own list (a subset of the registry)
    assert len(specs) == len(algorithms) * 4 * 2
    assert run_specs(specs, n_jobs=1, progress=False) == []
    from uavbench.experiments import store

    runs, curves = store.collect(tmp_path / "smoke")
    assert len(runs) == len(specs) and set(runs["algorithm"]) == algorithms
    assert (runs["iterations"] == 3).all()
    assert len(curves) == 4 * len(specs)


@pytest.mark.parametrize("override, message", [
    ("sweep.algorithms=[pso,nosuch]", "sweep.algorithms: unknown"),
    ("sweep.problems=[nowhere]", "sweep.problems: unknown"),
    ("sweep.seeds=[1,1,2]", "duplicate"),
    ("sweep.seeds=abc", "sweep.seeds"),
    ("budget.iterations=0", "budget.iterations"),
    ("sweep.algorithms=pso", "expected a non-empty list"),
])
def test_bad_sweeps_are_refused_before_any_run(tmp_path, override, message):
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        overrides = ["experiment=smoke", f"results_dir={tmp_path}", override]
        with pytest.raises(ValueError, match=message):
            plan(compose("config", overrides=overrides), overrides)
    assert not (tmp_path / "smoke").exists()
