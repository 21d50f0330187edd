"""Global sensitivity (SALib Sobol', Morris) and tuning (Optuna): designs, estimators, runs.

- the Sobol' estimator on the Ishigami function (Ishigami & Homma 1990; a = 7, b = 0.1),
  whose indices are known in closed form, through the design and analysis code the
  experiment uses (unit design -> values -> outputs -> SALib analysis);
- every bad input refused in one line before any run (range, unknown field, sample count,
  integer bounds, held-out seeds shared with the tuner);
- a small sensitivity_sobol and a small tune run end to end through the sweep and the store,
  and the report shows their sections.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest
import yaml
from hydra import compose, initialize_config_dir

from uavbench.experiments import store
from uavbench.experiments.hydra_app import rewrite
from uavbench.experiments.sensitivity import design, parse_space
from uavbench.experiments.sensitivity.space import Parameter
from uavbench.experiments.sensitivity.tune import check_tune, tune
from uavbench.experiments.sweep import plan, run_specs, write_design
from uavbench.paper_figures.global_sensitivity import (
    global_indices,
    morris_indices,
    plot_heatmap,
    plot_morris,
    plot_tornado,
    sobol_indices,
    strongest_pair,
    tuning_table,
)
from uavbench.paper_figures.report import build_report
from uavbench.paths import configs_dir

CONFIGS = str(configs_dir())
PI = math.pi
# Ishigami, a = 7, b = 0.1: V = a^2/8 + b pi^4/5 + b^2 pi^8/18 + 1/2
V = 49 / 8 + 0.1 * PI**4 / 5 + 0.01 * PI**8 / 18 + 0.5
V1 = 0.5 * (1 + 0.1 * PI**4 / 5) ** 2
V2 = 49 / 8
V13 = 0.01 * PI**8 * (1 / 18 - 1 / 50)
S1_EXACT = np.array([V1, V2, 0.0]) / V               # 0.314, 0.442, 0
ST_EXACT = np.array([V1 + V13, V2, V13]) / V         # 0.558, 0.442, 0.244
ISHIGAMI_SPACE = {f"x{i}": {"low": -PI, "high": PI, "scale": "linear"} for i in (1, 2, 3)}


def ishigami(values: dict[str, list[float]]) -> np.ndarray:
    x1, x2, x3 = (np.asarray(values[f"x{i}"]) for i in (1, 2, 3))
    return np.sin(x1) + 7 * np.sin(x2) ** 2 + 0.1 * x3**4 * np.sin(x1)


@pytest.fixture
def ishigami_params(monkeypatch):
    """A stand-in optimizer whose Params have fields x1..x3 (the space checks field names)."""
    import dataclasses

    from uavbench.experiments.sensitivity import space

    @dataclasses.dataclass(frozen=True)
    class Params:
        x1: float = 0.0
        x2: float = 0.0
        x3: float = 0.0

    class Ishigami:
        pass

    Ishigami.Params = Params
    monkeypatch.setattr(space, "get_algorithm", lambda name: Ishigami)


def test_sobol_indices_of_ishigami_match_the_closed_form(ishigami_params):
    # N = 1024 base samples (8192 points, < 1 s): S1/ST within 0.06 and 0.03 of the exact
    # values over seeds 0-2 (measured errors <= 0.015 and <= 0.005); the 95 % bootstrap
    # intervals are about +-0.06, so the check holds at a fraction of its tolerance
    section = {"method": "sobol", "samples": 1024, "second_order": True, "seed": 0,
               "parameters": ISHIGAMI_SPACE}
    record = design(section, ["ishigami"])
    assert len(record["variants"]) == 1024 * (2 * 3 + 2)
    first, pairs = sobol_indices(record, ishigami(record["values"]), seed=0)
    np.testing.assert_allclose(first["S1"], S1_EXACT, atol=0.06)
    np.testing.assert_allclose(first["ST"], ST_EXACT, atol=0.03)
    assert (first["S1_conf"] > 0).all() and (first["S1_conf"] < 0.1).all()
    # the one interaction, x1 x x3: S13 = V13 / V = 0.244 (Monte Carlo error ~0.06)
    s13 = pairs.set_index(["parameter_i", "parameter_j"]).loc[("x1", "x3"), "S2"]
    assert abs(s13 - V13 / V) < 0.08
    others = pairs[~((pairs["parameter_i"] == "x1") & (pairs["parameter_j"] == "x3"))]
    assert (others["S2"].abs() < 0.08).all()


def test_the_same_design_seed_gives_the_same_design_and_another_seed_another(ishigami_params):
    section = {"method": "sobol", "samples": 8, "seed": 3, "parameters": ISHIGAMI_SPACE}
    assert design(section, ["ishigami"]) == design(section, ["ishigami"])
    assert design({**section, "seed": 4}, ["ishigami"])["unit"] != \
        design(section, ["ishigami"])["unit"]


def test_morris_ranks_ishigami_and_marks_x3_as_interacting(ishigami_params):
    section = {"method": "morris", "samples": 200, "levels": 4, "seed": 0,
               "parameters": ISHIGAMI_SPACE}
    record = design(section, ["ishigami"])
    assert len(record["variants"]) == 200 * 4
    table = morris_indices(record, ishigami(record["values"])).set_index("parameter")
    # x3 acts only through x1 x x3: sigma well above |mu| (mu ~ 0 by symmetry)
    assert table.loc["x3", "sigma"] > 3 * abs(table.loc["x3", "mu"])
    assert (table["mu_star"] > 0).all()


def test_scales_map_the_unit_interval_as_documented():
    u = np.array([0.0, 0.25, 0.5, 0.999, 1.0])
    log = Parameter("velocity_fraction", 0.01, 1.0, "log").to_values(u)
    np.testing.assert_allclose(log, [0.01, 10 ** -1.5, 0.1, 10 ** (-2 * 0.001), 1.0],
                               rtol=1e-9)
    integer = Parameter("elite_count", 5, 8, "integer").to_values(u)
    assert integer.tolist() == [5, 6, 7, 8, 8] and integer.dtype == np.int64
    linear = Parameter("cognitive", 0.5, 2.5).to_values(u)
    np.testing.assert_allclose(linear, 0.5 + 2 * u, rtol=1e-11)
    cells = Parameter("p", 1, 4, "integer").to_values(np.linspace(0, 1, 4001))
    assert np.bincount(cells)[1:].tolist() == pytest.approx([1000, 1000, 1000, 1001], abs=2)


@pytest.mark.parametrize("entry, message", [
    ({"cognitive": {"low": 2.0, "high": 1.0}}, "expected low < high"),
    ({"cognitive": {"low": 1.0, "high": 1.0}}, "expected low < high"),
    ({"no_such_field": {"low": 0, "high": 1}}, r"fwlpso has no parameter\(s\) \['no_such"),
    ({"elite_count": {"low": 5.5, "high": 10, "scale": "integer"}},
     "elite_count.low: an integer parameter needs integer bounds"),
    ({"velocity_fraction": {"low": 0.0, "high": 1.0, "scale": "log"}}, "needs low > 0"),
    ({"cognitive": {"low": 0.5, "high": 2.5, "scale": "cubic"}}, "scale: expected one of"),
    ({"cognitive": {"low": "a", "high": 2.5}}, "cognitive.low: expected a finite number"),
])
def test_bad_spaces_are_refused_naming_the_field(entry, message):
    with pytest.raises(ValueError, match=message):
        parse_space(entry, ["fwlpso"])


@pytest.mark.parametrize("override, message", [
    ("sensitivity.samples=12", r"sensitivity.samples: .*power of 2, got 12 \(nearest: 8 or 16"),
    ("sensitivity.method=fast", "sensitivity.method: expected one of"),
    ("sensitivity.parameters.cognitive.low=3.0", "sensitivity.parameters.cognitive: expected "
                                                 "low < high"),
    ("+sensitivity.parameters.bogus={low: 0, high: 1}", "has no parameter"),
    ("sensitivity.parameters.elite_count.high=20.5", "integer bounds"),
    ("+sensitivity.extra=1", r"sensitivity: unknown field\(s\) \['extra'\]"),
])
def test_bad_designs_are_refused_before_any_run(tmp_path, override, message):
    overrides = ["experiment=sensitivity_sobol", f"results_dir={tmp_path}", override]
    with initialize_config_dir(config_dir=CONFIGS, version_base="1.3"):
        with pytest.raises(ValueError, match=message):
            plan(compose("config", overrides=overrides), overrides)
    assert not (tmp_path / "sensitivity_sobol").exists()


def test_bad_tuning_settings_are_refused():
    space = {"fwlpso": {"cognitive": {"low": 0.5, "high": 2.5}}}
    with pytest.raises(ValueError, match=r"tune.heldout: .* \[2\] are also in tune.seeds"):
        check_tune({"seeds": 3, "heldout": [2, 10], "spaces": space}, ["fwlpso"])
    with pytest.raises(ValueError, match=r"tune.spaces: no space for \['spso'\]"):
        check_tune({"spaces": space}, ["fwlpso", "spso"])
    with pytest.raises(ValueError, match="tune.trials: expected an integer >= 1"):
        check_tune({"trials": 0, "spaces": space}, ["fwlpso"])
    with pytest.raises(ValueError, match="tune.spaces.fwlpso.cognitive: expected low < high"):
        check_tune({"spaces": {"fwlpso": {"cognitive": {"low": 3, "high": 2}}}}, ["fwlpso"])


SMALL = ["sweep.problems=[sphere]", "sweep.seeds=[0,1]", "budget.iterations=5",
         "algorithm.params.population_size=30", "sensitivity.samples=4",
         "sensitivity.parameters.elite_count.high=20", "n_jobs=1", "progress=false"]


@pytest.mark.slow  # 16 s on the 2-core AMD VM
def test_a_small_sobol_experiment_runs_through_the_sweep_and_the_report(tmp_path):
    overrides = rewrite(["experiment=sensitivity_sobol", f"results_dir={tmp_path}", *SMALL])
    with initialize_config_dir(config_dir=CONFIGS, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        specs = plan(cfg, overrides)
        write_design(cfg, specs, overrides)  # as the sweep does when it runs
    points = 4 * (2 * 6 + 2)
    assert len(specs) == points * 2 and len({s["variant"] for s in specs}) == points
    record = json.loads((tmp_path / "sensitivity_sobol" / "design.json").read_text())
    # each point's overrides reached its runs' params, rounded integers included
    first = next(s for s in specs if s["variant"] == record["variants"][5])
    for p in record["parameters"]:
        assert first["params"][p["name"]] == record["values"][p["name"]][5]
    assert all(isinstance(v, int) for v in record["values"]["elite_count"])
    assert run_specs(specs, n_jobs=1, progress=False) == []
    assert run_specs(specs, n_jobs=1, progress=False) == []        # resumed: all done
    runs, _ = store.collect(tmp_path / "sensitivity_sobol")
    table, pairs, _ = global_indices(runs, record)
    assert set(table["output"]) <= {"mean", "std"} and len(table) % 6 == 0
    assert {"S1", "S1_conf", "ST", "ST_conf"} <= set(table.columns)
    assert len(pairs) == len(table) // 6 * 15                     # C(6, 2) pairs per output
    pair = strongest_pair(record, table, pairs)
    assert plot_tornado(table).axes and plot_heatmap(runs, record, pair).axes
    index = build_report([tmp_path / "sensitivity_sobol"], tmp_path / "report")
    page = index.read_text()
    assert "Sobol: first-order and total indices" in page and "fig-sensitivity_sobol-heatmap" \
        in page and "fig-sensitivity_sobol-sobol-tornado" in page


def test_a_small_morris_experiment_gives_the_morris_plane(tmp_path):
    overrides = rewrite(["experiment=sensitivity_morris", f"results_dir={tmp_path}",
                         *[o.replace("samples=4", "samples=3") for o in SMALL]])
    with initialize_config_dir(config_dir=CONFIGS, version_base="1.3"):
        cfg = compose("config", overrides=overrides)
        specs = plan(cfg, overrides)
        write_design(cfg, specs, overrides)  # as the sweep does when it runs
    assert len(specs) == 3 * (6 + 1) * 2
    assert run_specs(specs, n_jobs=1, progress=False) == []
    runs, _ = store.collect(tmp_path / "sensitivity_morris")
    record = json.loads((tmp_path / "sensitivity_morris" / "design.json").read_text())
    table, _, _ = global_indices(runs, record)
    assert {"mu_star", "sigma", "mu_star_conf"} <= set(table.columns)
    assert plot_morris(table).axes
    page = build_report([tmp_path / "sensitivity_morris"], tmp_path / "report").read_text()
    assert "Morris: mu* and sigma" in page and "fig-sensitivity_morris-morris-plane" in page


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
def test_a_small_tuning_is_seeded_held_out_and_reported(tmp_path):
    overrides = rewrite(["experiment=tune", f"results_dir={tmp_path}", "sweep.algorithms=[pso]",
                         "sweep.problems=[e1]", "tune.trials=3", "tune.seeds=2",
                         "tune.heldout=[100,101,102]", "budget.iterations=4",
                         "algorithm.params.population_size=30", "n_jobs=1", "progress=false"])
    with initialize_config_dir(config_dir=CONFIGS, version_base="1.3"):
        tuned = tune(compose("config", overrides=overrides), overrides)
        trials = pd.read_csv(tmp_path / "tune" / "trials.csv")
        again = tune(compose("config", overrides=overrides), overrides)   # same trials, cached
    assert again["pso"]["e1"]["params"] == tuned["pso"]["e1"]["params"]
    assert pd.read_csv(tmp_path / "tune" / "trials.csv").equals(trials)
    assert len(trials) == 3 and trials["tuning_mean"].min() == tuned["pso"]["e1"]["tuning_mean"]
    runs, _ = store.collect(tmp_path / "tune", write=False)
    held = runs[runs["variant"].str.startswith("heldout")]
    assert sorted(set(held["seed"])) == [100, 101, 102]
    assert not set(runs.loc[runs["variant"].str.startswith("trial"), "seed"]) & {100, 101, 102}
    table = tuning_table(runs)
    assert table.loc[0, "seeds"] == 3 and 0 <= table.loc[0, "p_ranksum"] <= 1
    assert json.loads(table.loc[0, "tuned_params"]).keys() <= {
        "velocity_fraction", "cognitive", "social", "inertia_damping"}
    saved = yaml.safe_load((tmp_path / "tune" / "tuned_params.yaml").read_text())
    assert saved["pso"]["e1"]["params"] == tuned["pso"]["e1"]["params"]
    page = build_report([tmp_path / "tune"], tmp_path / "report").read_text()
    assert "Tuning: default vs tuned on held-out seeds" in page
