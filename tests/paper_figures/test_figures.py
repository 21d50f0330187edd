"""The figures and the report page, on tiny synthetic stores (no optimizer, no real DEM)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uavbench.paper_figures import MissingInput, algorithm_order, scenario_order
from uavbench.paper_figures.cli import main as report_main
from uavbench.paper_figures.convergence import (
    convergence_summary,
    on_grid,
    plot_convergence,
    quantiles,
)
from uavbench.paper_figures.distributions import plot_boxplots, plot_histograms
from uavbench.paper_figures.paths import TopView, best_runs, parse_path, plot_paths
from uavbench.paper_figures.report import build_report, is_sensitivity
from uavbench.paper_figures.sensitivity import one_at_a_time, sensitivity_summary, varied_fields

INF = np.inf


def straight_path(offset: float) -> str:
    points = [[2.0, 2.0, 150.0]] + [[2.0 + k, 2.0 + k + offset, 150.0] for k in range(1, 4)] \
        + [[8.0, 8.0, 150.0]]
    return json.dumps(points)


def synthetic_runs(scenarios=("e1", "x9"), seeds=3) -> pd.DataFrame:
    rows = []
    for a, label, base in (("pso", "PSO", 5000.0), ("fwlpso", "FWL-PSO", 4900.0)):
        for p in scenarios:
            for seed in range(seeds):
                cost = INF if (a == "pso" and seed == 0) else base + 10 * seed
                rows.append({"run_key": f"{a}-{p}-{seed}", "experiment": "cmp", "algorithm": a,
                             "algorithm_label": label, "problem": p, "seed": seed,
                             "best_f": cost, "params": json.dumps({"population_size": 10}),
                             "path": straight_path(0.1 * seed + (a == "pso"))})
    return pd.DataFrame(rows)


def synthetic_curves(runs: pd.DataFrame) -> pd.DataFrame:
    rows = []
    for run in runs.itertuples():
        per_iteration = 10 if run.algorithm == "pso" else 5
        for it in range(4):
            best = INF if it == 0 and run.seed == 0 else 6000.0 - 100 * it + 10 * run.seed
            rows.append({"run_key": run.run_key, "experiment": run.experiment,
                         "algorithm": run.algorithm, "problem": run.problem, "seed": run.seed,
                         "iteration": it, "evaluations": per_iteration * (it + 1),
                         "best": best})
    return pd.DataFrame(rows)


def small_view() -> TopView:
    dem = np.add.outer(np.arange(9.0), np.arange(10.0))        # 9 rows x 10 cols
    return TopView(dem=dem, threats=[[5.0, 5.0, 1.0], [7.0, 3.0, 1.5]],
                   start=[2.0, 2.0, 150.0], end=[8.0, 8.0, 150.0])


# ---- helpers ----------------------------------------------------------------------------------


def test_orders():
    assert algorithm_order(["fwlpso", "zz", "de", "llso"]) == ["de", "llso", "fwlpso", "zz"]
    assert scenario_order(["e2", "foo", "s3", "e1"]) == ["s3", "e1", "e2", "foo"]


def test_step_function_on_an_evaluation_grid():
    grid = np.array([0, 10, 15, 25, 30, 40])
    values = on_grid(np.array([10, 20, 30]), np.array([5.0, 3.0, 1.0]), grid, extend="none")
    np.testing.assert_array_equal(values, [np.nan, 5, 5, 3, 1, np.nan])
    held = on_grid(np.array([10, 20, 30]), np.array([5.0, 3.0, 1.0]), grid, extend="hold")
    assert held[-1] == 1.0
    with pytest.raises(ValueError, match="extend"):
        on_grid(np.array([1]), np.array([1.0]), grid, extend="zero")


def test_quantiles_with_inf_and_missing_values():
    M = np.array([[1.0, 1.0, np.nan], [2.0, INF, np.nan], [INF, INF, 4.0]])
    np.testing.assert_array_equal(quantiles(M, 0.5), [2.0, INF, 4.0])
    np.testing.assert_array_equal(quantiles(M, 0.25), [1.5, INF, 4.0])
    np.testing.assert_array_equal(quantiles(M, 0.75), [INF, INF, 4.0])


def test_convergence_summary_over_iterations_and_evaluations():
    curves = synthetic_curves(synthetic_runs(("e1",)))
    summary = convergence_summary(curves, "iteration", scale=1.0)
    fwl = summary[summary["algorithm"] == "fwlpso"].set_index("x")
    # iteration 0: seeds 0, 1, 2 -> inf, 6010, 6020: median 6020, q25 between 6010 and 6020
    assert fwl.loc[0.0, "median"] == 6020.0 and fwl.loc[0.0, "q25"] == 6015.0
    assert fwl.loc[0.0, "q75"] == INF
    # iteration 3: 5700, 5710, 5720
    assert fwl.loc[3.0, ["median", "q25", "q75"]].tolist() == [5710.0, 5705.0, 5715.0]
    assert (fwl["runs"] == 3).all()
    by_fe = convergence_summary(curves, "evaluations", scale=1.0, points=4, extend="none")
    # common grid 5 .. 40; fwlpso's runs end at 20 evaluations: no value at 40
    fwl = by_fe[by_fe["algorithm"] == "fwlpso"]
    np.testing.assert_allclose(fwl["x"], [5.0, 50 / 3, 85 / 3, 40.0])
    # at 16.7 evaluations fwlpso's last record is iteration 2 (15): 5800, 5810, 5820
    np.testing.assert_array_equal(fwl["median"], [6020.0, 5810.0, np.nan, np.nan])
    np.testing.assert_array_equal(fwl["runs"], [3, 3, 0, 0])
    pso = by_fe[by_fe["algorithm"] == "pso"]     # records at 10, 20, 30, 40 evaluations
    np.testing.assert_array_equal(pso["median"], [np.nan, 6020.0, 5910.0, 5710.0])


def test_plot_convergence_draws_one_line_per_algorithm():
    curves = synthetic_curves(synthetic_runs())
    fig = plot_convergence(curves, ["e1", "x9"], labels={"pso": "PSO"})
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axes) == 2
    assert [line.get_label() for line in axes[0].lines] == ["PSO", "fwlpso"]
    with pytest.raises(MissingInput):
        plot_convergence(curves.iloc[:0], ["e1"])


# ---- Fig. 4 -----------------------------------------------------------------------------------


def test_best_runs_and_parse_path():
    runs = synthetic_runs(("e1",))
    best = best_runs(runs).set_index("algorithm")
    assert best.loc["pso", "seed"] == 1 and best.loc["fwlpso", "seed"] == 0
    assert parse_path(straight_path(0.0)).shape == (5, 3)
    with pytest.raises(ValueError, match="path"):
        parse_path("[[1, 2]]")


def test_plot_paths_on_a_synthetic_dem():
    fig = plot_paths(synthetic_runs(), "e1", view=small_view())
    ax = fig.axes[0]
    labels = [line.get_label() for line in ax.lines]
    assert labels == ["PSO (5010)", "FWL-PSO (4900)", "start", "end"]
    assert len(ax.patches) == 2                                   # the two threat circles
    np.testing.assert_allclose(ax.lines[1].get_xydata()[:, 1], [2, 3, 4, 5, 8])
    assert (ax.get_xlim(), ax.get_ylim()) == ((0.5, 10.5), (0.5, 9.5))
    # the DEM (0 .. 17 m) is drawn as filled contours, with a colour bar beside
    contour = ax.collections[0]
    assert (contour.zmin, contour.zmax) == (0.0, 17.0)
    assert len(fig.axes) == 2
    with pytest.raises(MissingInput, match="no runs"):
        plot_paths(synthetic_runs(), "e3", view=small_view())


def test_top_view_refuses_bad_input():
    with pytest.raises(ValueError, match="TopView.dem"):
        TopView(dem=np.zeros(5), threats=[], start=[1, 1, 1], end=[2, 2, 2])
    with pytest.raises(ValueError, match="TopView.start"):
        TopView(dem=np.zeros((3, 3)), threats=[], start=[1, 1], end=[2, 2, 2])


# ---- distributions ----------------------------------------------------------------------------


def test_boxplots_and_histograms_count_inf_runs():
    runs = synthetic_runs()
    fig = plot_boxplots(runs)
    ticks = [t.get_text() for t in fig.axes[0].get_yticklabels()]   # bottom to top
    assert ticks == ["FWL-PSO", "PSO (1 of 3 inf)"]
    fig = plot_histograms(runs, "e1", bins=5)
    titles = [ax.get_title() for ax in fig.axes if ax.get_visible()]
    assert titles == ["PSO (1 inf)", "FWL-PSO"]
    # 2 finite PSO runs and 3 FWL-PSO runs in the bars
    assert sum(p.get_height() for p in fig.axes[0].patches) == 2
    assert sum(p.get_height() for p in fig.axes[1].patches) == 3


# ---- sensitivity ------------------------------------------------------------------------------


def sensitivity_runs() -> pd.DataFrame:
    base = {"elite_count": 25, "weiszfeld_iterations": 25, "velocity_fraction": 0.5}
    settings = [base, {**base, "elite_count": 5}, {**base, "elite_count": 50},
                {**base, "velocity_fraction": 0.1},
                {**base, "elite_count": 5, "velocity_fraction": 0.1}]     # two at once
    rows = []
    for i, setting in enumerate(settings):
        for seed in range(3):
            rows.append({"experiment": "sens", "algorithm": "fwlpso", "problem": "e1",
                         "seed": seed, "params": json.dumps(setting),
                         "best_f": 1000.0 * i + seed if i != 3 or seed else INF})
    return pd.DataFrame(rows)


def test_one_at_a_time_split():
    runs = sensitivity_runs()
    assert varied_fields(runs) == ["elite_count", "velocity_fraction"]
    rows, left_out = one_at_a_time(runs)
    assert left_out == 3
    p_values = rows.loc[rows["field"] == "elite_count", "value"].unique()
    assert sorted(p_values) == [5, 25, 50] and all(isinstance(v, int) for v in p_values)
    assert sorted(rows.loc[rows["field"] == "velocity_fraction", "value"].unique()) == [0.1,
                                                                                        0.5]
    with pytest.raises(ValueError, match="not in params"):
        one_at_a_time(runs, fields=["social"])


def test_sensitivity_summary_medians():
    summary = sensitivity_summary(sensitivity_runs(), scale=1.0).set_index(["symbol", "value"])
    # p = 5: setting 1 -> 1000, 1001, 1002; base (p = 25): 0, 1, 2
    assert summary.loc[("p", 5), "median"] == 1001.0
    assert summary.loc[("p", 25), ["median", "q25", "q75"]].tolist() == [1.0, 0.5, 1.5]
    assert summary.loc[("p", 50), "runs"] == 3
    assert [type(v) for v in summary.xs("p").index] == [int, int, int]
    # alpha = 0.1: inf, 3001, 3002 -> median 3002, one infeasible
    assert summary.loc[("α", 0.1), "median"] == 3002.0
    assert summary.loc[("α", 0.1), "infeasible"] == 1
    assert is_sensitivity(sensitivity_runs()) and not is_sensitivity(synthetic_runs())


# ---- the report -------------------------------------------------------------------------------


def write_store(directory: Path, runs: pd.DataFrame, curves: pd.DataFrame | None) -> Path:
    directory.mkdir(parents=True)
    runs.to_parquet(directory / "runs.parquet")
    if curves is not None:
        curves.to_csv(directory / "curves.csv", index=False)
    return directory


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
def test_report_builds_one_self_contained_page(tmp_path):
    runs = synthetic_runs()
    comparison = write_store(tmp_path / "cmp", runs, synthetic_curves(runs))
    sensitivity = write_store(tmp_path / "sens", sensitivity_runs(), None)
    out = tmp_path / "report"
    # Fig. 4 for e1 on a synthetic DEM; x9 is no known scenario: skipped with a note
    index = build_report([comparison, sensitivity], out, views={"e1": small_view()})
    assert index == out / "index.html"
    page = index.read_text()
    figures = set(re.findall(r'<figure id="fig-([^"]+)"', page))
    assert figures == {"cmp-paths-e1", "cmp-convergence-iteration",
                       "cmp-convergence-evaluations", "cmp-boxplots", "cmp-histograms-e1",
                       "cmp-histograms-x9", "cmp-cd-diagram", "cmp-ecdf", "cmp-fixed-budget",
                       "sens-sensitivity"}
    assert page.count('src="data:image/png;base64,') == len(figures)
    assert 'id="skip-cmp-paths-x9"' in page and "unknown scenario" in page
    assert "<script" not in page and 'src="http' not in page
    # e1 and x9 have no published numbers: no "beside the paper" table, no paper columns
    assert "Final cost per algorithm and instance" in page and "Friedman" in page
    assert "beside the paper" not in page and "Paper mean" not in page
    assert "2 of 3" in page and "3 of 3" in page           # feasible k of n per cell
    for name in ("cmp/table2.csv", "cmp/table2.tex", "cmp/stats/pairwise.csv",
                 "cmp/stats/cd_diagram.png", "cmp/figures/cmp-paths-e1.png",
                 "sens/sensitivity.csv"):
        assert (out / name).is_file(), name


def test_report_without_curves_or_paths_notes_what_it_skipped(tmp_path):
    runs = synthetic_runs(("e1",)).drop(columns="path")
    store = write_store(tmp_path / "cmp", runs, None)
    out = tmp_path / "report"
    assert report_main([str(store), "--out", str(out)]) == 0
    page = (out / "index.html").read_text()
    assert 'id="skip-cmp-paths"' in page and "no &#x27;path&#x27; column" in page
    assert 'id="skip-cmp-convergence-iteration"' in page
    assert 'id="fig-cmp-boxplots"' in page


def test_report_refuses_a_directory_without_runs(tmp_path, capsys):
    assert report_main([str(tmp_path), "--out", str(tmp_path / "r")]) == 2
    assert "no runs.parquet or runs.csv" in capsys.readouterr().err

