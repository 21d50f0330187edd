"""A sweep cell's config (experiments/cells.py): the config Hydra composes for it, with the
group choices composed once for the cells that share them."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uavbench.experiments import cells
from uavbench.experiments.hydra_app import rewrite
from uavbench.experiments.sweep import plan, planner_tasks
from uavbench.paths import configs_dir

CONFIGS = configs_dir()
ROOT = Path(__file__).resolve().parents[2]
GROUPS = ["experiment=table2_embedded", "algorithm=fwlpso", "problem=e2"]
CELLS = [
    [*GROUPS, "variant='spherical'", "algorithm.encoding=spherical", "seed=3"],
    [*GROUPS, "+extra.note=x", "~initialisation", "budget={iterations: 7, evaluations: null}"],
    ["algorithm.params.elite_count=5", *GROUPS, "sweep.algorithms=[pso,de]", "problem.cost=paper"],
    GROUPS,
]


@pytest.fixture(autouse=True)
def hydra():
    cells.clear()
    with initialize_config_dir(config_dir=str(CONFIGS), version_base="1.3"):
        yield
    cells.clear()


def _same(ours, theirs) -> None:
    assert OmegaConf.to_yaml(ours) == OmegaConf.to_yaml(theirs)
    assert OmegaConf.to_container(ours, resolve=True) == OmegaConf.to_container(theirs,
                                                                                resolve=True)
    assert OmegaConf.is_struct(ours) == OmegaConf.is_struct(theirs)


@pytest.mark.parametrize("overrides", CELLS, ids=lambda o: " ".join(o))
def test_a_cell_is_the_config_hydra_composes(overrides):
    _same(cells.compose_cell(overrides), compose("config", overrides=overrides))
    _same(cells.compose_cell(overrides), compose("config", overrides=overrides))  # its base again


def _counted(monkeypatch) -> list[list[str]]:
    calls, real = [], cells.compose
    monkeypatch.setattr(cells, "compose", lambda name, overrides: calls.append(list(overrides))
                        or real(name, overrides=overrides))
    return calls


def test_cells_that_share_their_group_choices_share_one_compose(monkeypatch):
    calls = _counted(monkeypatch)
    five = cells.compose_cell([*GROUPS, "algorithm.params.elite_count=5"])
    ten = cells.compose_cell([*GROUPS, "algorithm.params.elite_count=10"])
    assert calls == [GROUPS]  # one compose, of the group choices alone
    assert (five.algorithm.params.elite_count, ten.algorithm.params.elite_count) == (5, 10)
    cells.compose_cell(["algorithm=pso", *GROUPS[:1], "problem=e2"])  # other choices: composed
    assert len(calls) == 2
    cells.clear()  # a new plan composes afresh
    cells.compose_cell(GROUPS)
    assert len(calls) == 3


def test_what_cannot_be_split_is_composed_whole_and_errors_are_hydras(monkeypatch):
    bad = [*GROUPS, "algorithm.params.no_such_field=1"]
    with pytest.raises(Exception) as ours:
        cells.compose_cell(bad)
    with pytest.raises(Exception) as theirs:
        compose("config", overrides=bad)
    assert type(ours.value) is type(theirs.value) and str(ours.value) == str(theirs.value)
    calls = _counted(monkeypatch)
    for whole in ([*GROUPS, "hydra.job.name=x"], [*GROUPS, "seed=1,2"]):
        calls.clear()
        try:
            cells.compose_cell(whole)
        except Exception:  # noqa: BLE001 - a sweep override: Hydra's compose refuses it
            pass
        assert calls == [whole]  # Hydra's compose, whole


def _data() -> str:
    return os.environ.get("UAVBENCH_TEST_DATA") or str(ROOT.parent / "shared" / "data")


FAST = ("facade", "fidelity", "suite_smoke", "tune")
EXPERIMENTS = sorted(p.stem for p in (CONFIGS / "experiment").glob("*.yaml"))


@pytest.mark.parametrize("experiment", [
    name if name in FAST else pytest.param(name, marks=pytest.mark.slow)  # 2-42 s each
    for name in EXPERIMENTS])
def test_every_experiment_plans_the_specs_of_hydra_composing_every_cell(experiment, monkeypatch,
                                                                        tmp_path):
    if not Path(_data()).is_dir():
        pytest.skip("the Christmas Island DEMs are needed to plan every experiment")
    overrides = rewrite([f"experiment={experiment}", f"data_dir={_data()}", "sweep.seeds=[0]",
                         f"results_dir={tmp_path}"])
    ours = plan(compose("config", overrides=overrides), overrides)
    with monkeypatch.context() as whole:
        whole.setattr(cells, "_split", lambda overrides: None)  # each cell composed by Hydra
        theirs = plan(compose("config", overrides=overrides), overrides)
    assert len(ours) > 0
    assert json.dumps(ours, sort_keys=True, default=str) == \
        json.dumps(theirs, sort_keys=True, default=str)


def test_forked_planners_take_an_algorithms_rows_together_and_every_planner_works():
    assert planner_tasks(["pso", "de", "pso", "de"], 2) == [[0, 2], [1, 3]]
    assert planner_tasks(["fwlpso"] * 5, 2) == [[0, 1], [2, 3, 4]]  # a design's one algorithm
    assert planner_tasks(["pso", "de", "ga"], 2) == [[0], [1], [2]]
    tasks = planner_tasks(["a", "b", "a", "c", "a", "a"], 4)
    assert sorted(i for task in tasks for i in task) == list(range(6)) and len(tasks) == 4


def test_without_hydras_internals_every_cell_is_composed_whole(monkeypatch):
    def moved():
        raise AttributeError("a Hydra release without _parse_overrides_and_create_caching_repo")

    monkeypatch.setattr(cells, "_hydra_repository", moved)
    calls = _counted(monkeypatch)
    ours = cells.compose_cell(CELLS[0])
    assert calls == [CELLS[0]]  # Hydra's compose, whole, as before
    _same(ours, compose("config", overrides=CELLS[0]))
