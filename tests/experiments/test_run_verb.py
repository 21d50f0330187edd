"""``uavbench run``: a suite instance runs the suite's protocol, and a problem yaml is named by
its path (experiments/run.py, experiments/hydra_app.py, configs/config.yaml)."""

from __future__ import annotations

import json
from pathlib import Path

import pandas as pd
import pytest
import yaml
from forked import forked_cli
from hydra import compose, initialize_config_module

from uavbench.experiments.specs import make_specs
from uavbench.paths import CONFIG_MODULE, configs_dir
from uavbench.problems.terrain import suite

INSTANCE = "g1-smooth-sparse-k10-0"  # procedural terrain: runs anywhere
TINY = ["algorithm=pso", "algorithm.params.population_size=10"]


def _protocol(overrides: list[str], spec: bool = False) -> tuple[dict, int]:
    """(budget, max_redraws) of the composed config, or of its run spec (``make_specs``)."""
    suite.register_configs()
    with initialize_config_module(config_module=CONFIG_MODULE, version_base="1.3"):
        cfg = compose("config", overrides=[*overrides, *TINY])
    if spec:
        made = make_specs(cfg)[0]
        return made["budget"], made["max_redraws"]
    budget = {k: v for k, v in dict(cfg.budget).items() if k != "seconds" or v is not None}
    return budget, cfg.initialisation.max_redraws  # a null wall limit as the spec drops it


def _run_config(results: Path, experiment: str = "single") -> dict:
    (directory,) = (results / experiment / "runs").iterdir()
    return yaml.safe_load((directory / "config.yaml").read_text())


def test_the_suite_protocol_is_the_suite_experiments():
    """The instance family's protocol and the suite experiment's are one: 20,000 evaluations,
    no initial redraws."""
    raw = yaml.safe_load((configs_dir() / "experiment" / "suite.yaml").read_text())
    assert suite.PROTOCOL["budget"] == raw["budget"]
    assert suite.PROTOCOL["initialisation"] == raw["initialisation"]


def test_a_suite_instance_runs_the_suite_protocol_unless_told_otherwise():
    suite_protocol = ({"iterations": None, "evaluations": 20000}, 0)
    assert _protocol([f"problem={INSTANCE}"], spec=True) == suite_protocol
    assert _protocol([f"problem={INSTANCE}", "budget.iterations=5"]) == (
        {"iterations": 5, "evaluations": 20000}, 0)  # the key told, the protocol's others
    # an experiment's protocol wins over the family's; the built-in scenarios keep the defaults
    assert _protocol(["experiment=smoke", f"problem={INSTANCE}"])[0]["iterations"] == 3
    assert _protocol(["problem=e1"]) == ({"iterations": 150, "evaluations": None}, 1000)


def test_run_on_an_instance_says_its_protocol_and_an_override_replaces_a_key(tmp_path):
    done = forked_cli("run", f"problem={INSTANCE}", "budget.iterations=5", *TINY,
                      f"results_dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "protocol suite with budget.iterations=5 from the command line: 5 iterations or " \
        "20000 evaluations, no initial redraws" in done.stdout
    assert "after 60 evaluations, 5 iterations" in done.stdout  # 10 initial, no redraw, 5 x 10
    config = _run_config(tmp_path)
    assert config["budget"] == {"iterations": 5, "evaluations": 20000}
    assert config["max_redraws"] == 0


@pytest.mark.slow  # 20,000 evaluations on the terrain cost
def test_run_on_an_instance_spends_the_suites_20000_evaluations(tmp_path):
    done = forked_cli("run", f"problem={INSTANCE}", "algorithm=pso",
                      "algorithm.params.population_size=50", f"results_dir={tmp_path}",
                      cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "protocol suite: 20000 evaluations, no initial redraws" in done.stdout
    (directory,) = (tmp_path / "single" / "runs").iterdir()
    summary = json.loads((directory / "summary.json").read_text())
    assert summary["evaluations"] == 20000 and summary["iterations"] == 399  # 50 + 399 x 50


def _ball(where: Path, name: str | None = "ball") -> Path:
    """A problem yaml outside the repository: the built-in sphere kind, 4 dimensions."""
    where.mkdir(parents=True, exist_ok=True)
    fields = {"kind": "sphere", "dim": 4, "lower_bound": -1.0, "upper_bound": 1.0}
    path = where / "ball.yaml"
    path.write_text(yaml.safe_dump({**fields, **({"name": name} if name else {})}))
    return path


def test_run_takes_a_problem_yaml_by_its_path(tmp_path):
    _ball(tmp_path / "mine", name=None)  # no name: the file's stem
    done = forked_cli("run", "problem=mine/ball.yaml", *TINY, "budget.iterations=2",
                      f"results_dir={tmp_path / 'results'}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "pso on ball seed 0" in done.stdout
    config = _run_config(tmp_path / "results")
    assert config["problem"]["kind"] == "sphere" and config["problem"]["dim"] == 4


def test_a_sweep_takes_problem_yamls_by_their_paths_beside_built_in_ones(tmp_path):
    path = _ball(tmp_path / "mine")
    done = forked_cli("sweep", f"sweep.problems=[{path},sphere]", "sweep.algorithms=[pso]",
                      "sweep.seeds=[0,1]", *TINY, "budget.iterations=2", "n_jobs=2",
                      "progress=false", "experiment_name=files",
                      f"results_dir={tmp_path / 'results'}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    runs = pd.read_parquet(tmp_path / "results" / "files" / "runs.parquet")
    assert sorted(zip(runs.problem, runs.seed, strict=True)) == [
        ("ball", 0), ("ball", 1), ("sphere", 0), ("sphere", 1)]


@pytest.mark.parametrize("verb, override, field", [
    ("run", "problem=mine/none.yaml", "problem"),
    ("sweep", "sweep.problems=[mine/none.yaml]", "sweep.problems"),
    ("run", "problem=mine/list.yaml", "problem"),
])
def test_a_missing_or_bad_problem_file_is_one_line_naming_the_field(tmp_path, verb, override,
                                                                     field):
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "list.yaml").write_text("- 1\n- 2\n")
    done = forked_cli(verb, override, f"results_dir={tmp_path / 'results'}", cwd=tmp_path)
    assert done.returncode == 2, done.stdout
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and f"error: {field}: " in lines[0] and "mine/" in lines[0], lines
    assert not (tmp_path / "results").exists()


def test_run_refuses_an_unknown_fused_mode_in_one_line(tmp_path):
    done = forked_cli("run", "problem=e1", "algorithm=pso", "fused=sometimes",
                      f"results_dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert lines == ["uavbench run: error: config.fused: expected one of ['auto', 'always', "
                     "'never'], got 'sometimes'"]
    assert not list(tmp_path.iterdir())
