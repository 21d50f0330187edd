"""Fixed-target analysis (targets, ECDF, ERT, fixed budget), suite statistics, CD layout."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from uavbench.paper_figures import anytime, stats
from uavbench.paper_figures.convergence import convergence_summary, on_grid
from uavbench.paper_figures.report import build_report

INF = np.inf


def hand_curves() -> pd.DataFrame:
    """Problem p: algorithm A (runs a0, a1, 30 evaluations), B (b0, b1, 20 evaluations).

    Costs sit off the targets 8, 4, 2, 1 (their float values may be a hair below).
    """
    records = {
        ("A", "a0"): [(10, 8.0), (20, 3.9), (30, 1.9)],
        ("A", "a1"): [(10, INF), (20, 8.0), (30, 8.0)],
        ("B", "b0"): [(10, 3.9), (20, 1.0)],
        ("B", "b1"): [(10, INF), (20, INF)],          # never feasible
    }
    rows = [{"run_key": run, "experiment": "x", "variant": "default", "algorithm": algorithm,
             "problem": "p", "seed": int(run[1]), "iteration": i, "evaluations": e,
             "best": b}
            for (algorithm, run), points in records.items()
            for i, (e, b) in enumerate(points)]
    return pd.DataFrame(rows)


# ---- targets, hitting times, ERT, ECDF -----------------------------------------------------


def test_targets_are_log_spaced_from_the_reference_to_the_best():
    by_factor = anytime.targets(hand_curves(), n_targets=4, reference="factor", factor=8.0)
    np.testing.assert_allclose(by_factor["target"], [8.0, 4.0, 2.0, 1.0])
    assert by_factor["target_index"].tolist() == [1, 2, 3, 4]
    # "initial": median of the first feasible best of a0, a1, b0 = median(8, 8, 3.9) = 8
    initial = anytime.targets(hand_curves(), n_targets=4)
    np.testing.assert_allclose(initial["target"], [8.0, 4.0, 2.0, 1.0])
    assert (initial["f_best"] == 1.0).all() and "log-spaced" in initial["rule"].iloc[0]
    with pytest.raises(ValueError, match="n_targets"):
        anytime.targets(hand_curves(), n_targets=0)
    with pytest.raises(ValueError, match="reference"):
        anytime.targets(hand_curves(), reference="worst")


def test_an_instance_never_feasible_gets_no_targets():
    curves = hand_curves()
    curves.loc[curves["run_key"] == "b1", "problem"] = "q"     # q: all +inf
    table = anytime.targets(curves, n_targets=3)
    assert set(table["problem"]) == {"p"}


def test_hitting_times_and_ert_by_hand():
    table = anytime.targets(hand_curves(), 4, "factor", 8.0)
    hits = anytime.hitting_times(hand_curves(), table).set_index(["run", "target_index"])
    assert hits.loc["a0", "hit"].tolist() == [10, 20, 30, INF]
    assert hits.loc["a1", "hit"].tolist() == [20, INF, INF, INF]
    assert hits.loc["b0", "hit"].tolist() == [10, 10, 20, 20]
    assert hits.loc["b1", "hit"].tolist() == [INF] * 4          # +inf reaches nothing
    assert hits.loc["a1", "used"].iloc[0] == 30 and hits.loc["b1", "used"].iloc[0] == 20
    ert = anytime.ert_table(hits.reset_index()).set_index(["method", "target_index"])
    # A: t=8 (10 + 20) / 2; t=4 (20 + 30) / 1; t=2 (30 + 30) / 1; t=1 none
    assert ert.loc["A", "ert"].tolist() == [15.0, 50.0, 60.0, INF]
    # B: t=8 (10 + 20) / 1; t=4 (10 + 20) / 1; t=2 and t=1 (20 + 20) / 1
    assert ert.loc["B", "ert"].tolist() == [30.0, 30.0, 40.0, 40.0]
    assert ert.loc[("A", 1), "successes"] == 2 and ert.loc[("B", 4), "runs"] == 2


def test_ecdf_by_hand_per_instance_and_pooled():
    curves = hand_curves()
    extra = pd.DataFrame([{"run_key": "q0", "experiment": "x", "variant": "default",
                           "algorithm": "A", "problem": "q", "seed": 0, "iteration": 0,
                           "evaluations": 10, "best": 5.0}])
    curves = pd.concat([curves, extra], ignore_index=True)
    table = anytime.targets(curves, 4, "factor", 8.0)
    hits = anytime.hitting_times(curves, table)
    ecdf = anytime.ecdf(hits, np.array([5.0, 10.0, 20.0, 30.0]))
    ecdf = ecdf.set_index(["group", "method"])
    # p, A: 8 pairs; reached by 10: a0/t8; by 20: + a0/t4, a1/t8; by 30: + a0/t2
    np.testing.assert_allclose(ecdf.loc[("p", "A"), "fraction"], [0, 1 / 8, 3 / 8, 4 / 8])
    # p, B: by 10: b0/t8, b0/t4; by 20: + b0/t2, b0/t1; b1 never
    np.testing.assert_allclose(ecdf.loc[("p", "B"), "fraction"], [0, 2 / 8, 4 / 8, 4 / 8])
    # all instances, A: 12 pairs (q's four targets 40 .. 5 are all hit at 10)
    pooled = ecdf.loc[(anytime.ALL, "A")]
    assert (pooled["pairs"] == 12).all()
    np.testing.assert_allclose(pooled["fraction"], [0, 5 / 12, 7 / 12, 8 / 12])
    grouped = anytime.ecdf(hits, np.array([30.0]), group_of={"p": "G", "q": "G"})
    assert set(grouped["group"]) == {"G", anytime.ALL}


def test_instance_groups_drop_a_trailing_instance_id():
    groups = anytime.instance_groups(["g1-rough-dense-k10-3", "g1-rough-dense-k10-12", "e1",
                                      "s2"])
    assert groups == {"g1-rough-dense-k10-3": "g1-rough-dense-k10",
                      "g1-rough-dense-k10-12": "g1-rough-dense-k10", "e1": "e1", "s2": "s2"}


def test_methods_name_non_default_variants():
    curves = hand_curves()
    curves.loc[curves["algorithm"] == "B", "variant"] = "spherical"
    assert set(anytime.method_names(curves)) == {"A", "B [spherical]"}


# ---- fixed budget: monotone medians ------------------------------------------------------


def random_curves(seed: int = 0, runs: int = 9) -> pd.DataFrame:
    """Runs that start, stop and become feasible at different evaluation counts."""
    rng = np.random.default_rng(seed)
    rows = []
    for r in range(runs):
        population = int(rng.integers(5, 40))
        iterations = int(rng.integers(2, 30))
        best = np.minimum.accumulate(rng.uniform(1, 100, iterations) * (1 + 0.01 * r))
        best[: int(rng.integers(0, 3))] = INF                   # infeasible at first
        rows += [{"run_key": f"r{r}", "algorithm": "A", "problem": "p", "seed": r,
                  "iteration": i, "evaluations": population * (i + 1), "best": b}
                 for i, b in enumerate(best)]
    return pd.DataFrame(rows)


def non_increasing(values: np.ndarray) -> bool:
    return bool(np.all(values[1:] <= values[:-1]))      # inf <= inf holds


@pytest.mark.parametrize("seed", range(5))
def test_fixed_budget_medians_never_increase(seed):
    table = anytime.fixed_budget(random_curves(seed), points=60)
    assert (table["runs"] == 9).all()                     # the same runs at every budget
    for column in ("median", "q25", "q75"):
        assert non_increasing(table[column].to_numpy()), column
    # the evaluation-axis Fig. 5 now reads the curves the same way
    summary = convergence_summary(random_curves(seed), "evaluations", scale=1.0, points=60)
    assert non_increasing(summary["median"].to_numpy())


def test_the_old_reading_could_go_up_and_carry_does_not():
    # run 0 stops early at cost 1; runs 1 and 2 go on to 5 and 6
    curves = pd.DataFrame([
        {"run_key": k, "algorithm": "A", "problem": "p", "seed": s, "iteration": i,
         "evaluations": e, "best": b}
        for k, s, points in (("r0", 0, [(10, 4.0), (20, 1.0)]),
                             ("r1", 1, [(10, 9.0), (20, 9.0), (40, 5.0)]),
                             ("r2", 2, [(10, 8.0), (20, 7.0), (40, 6.0)]))
        for i, (e, b) in enumerate(points)])
    old = convergence_summary(curves, "evaluations", 1.0, points=4, extend="none")
    # grid 10, 20, 30, 40: r0 leaves the median at 30 and it rises from 7 to 8
    np.testing.assert_allclose(old["median"], [8.0, 7.0, 8.0, 5.5])
    new = convergence_summary(curves, "evaluations", 1.0, points=4)
    np.testing.assert_allclose(new["median"], [8.0, 7.0, 7.0, 5.0])
    np.testing.assert_array_equal(on_grid(np.array([10, 20]), np.array([3.0, 2.0]),
                                          np.array([5.0, 15.0, 99.0])), [INF, 3.0, 2.0])


def test_fixed_budget_by_hand_with_inf():
    table = anytime.fixed_budget(hand_curves(), points=3).set_index(["method", "evaluations"])
    grid = np.geomspace(10, 30, 3)
    a = table.loc["A"].loc[grid]
    # A at 10 and 17.3: (8, inf) -> inf; at 30: (1.9, 8) -> 4.95, q25 1.9 + 6.1 / 4
    np.testing.assert_allclose(a["median"], [INF, INF, 4.95])
    np.testing.assert_allclose(a["q25"], [INF, INF, 3.425])
    # B: b0 held at 1 after its end at 20, b1 never feasible: every quantile of (x, inf)
    # interpolates towards inf
    b = table.loc["B"].loc[grid]
    assert np.isposinf(b[["median", "q25", "q75"]].to_numpy()).all()
    assert (b["runs"] == 2).all()


# ---- suite statistics ------------------------------------------------------------------------


def suite_runs(methods=("fwlpso", "pso", "de"), blocks=2, seeds=3) -> pd.DataFrame:
    rows = [{"run_key": f"{m}-{b}-{s}", "experiment": "cmp", "variant": "default",
             "algorithm": m, "problem": f"i{b}", "seed": s,
             "best_f": 100.0 + 10 * j + s + (INF if (m == "de" and s == 0) else 0)}
            for j, m in enumerate(methods) for b in range(blocks) for s in range(seeds)]
    return pd.DataFrame(rows)


def test_wins_ties_losses_from_the_rivals_side():
    pairwise = pd.DataFrame({
        "block": ["i0", "i0", "i1", "i1", "i2"], "reference": "fwlpso",
        "rival": ["pso", "de", "pso", "de", "pso"],
        "reference_is": ["better", "worse", "no difference", "better", "better"]})
    table = anytime.wins_ties_losses(pairwise).set_index("algorithm")
    assert table.loc["pso", ["wins", "ties", "losses", "instances"]].tolist() == [0, 1, 2, 3]
    assert table.loc["de", ["wins", "ties", "losses", "instances"]].tolist() == [1, 0, 1, 2]
    assert (table["vs"] == "fwlpso").all()


def test_power_warnings_name_what_is_too_small():
    runs = suite_runs()
    result = stats.friedman(runs)
    text = " ".join(anytime.power_warnings(runs, result))
    assert "fewer than 5 runs" in text and "fewest: 3" in text
    assert "2 instance(s) for 3 methods" in text
    assert "no two methods can be separated" in text       # CD = 2.34 >= k - 1 = 2
    enough = suite_runs(("fwlpso", "pso"), blocks=12, seeds=5)
    assert anytime.power_warnings(enough, stats.friedman(enough), "fwlpso") == []


def test_power_warnings_when_holm_cannot_reach_alpha():
    # 5 runs a cell: the exact two-sided p of perfectly separated samples is 2 / C(10, 5)
    few_rivals = suite_runs(("fwlpso", "pso", "de"), blocks=12, seeds=5)
    assert anytime.power_warnings(few_rivals, None, "fwlpso") == []     # 2 x 2/252 < 0.05
    many = suite_runs(tuple(f"m{i}" for i in range(9)) + ("fwlpso",), blocks=3, seeds=5)
    text = " ".join(anytime.power_warnings(many, None, "fwlpso"))
    # 9 rivals: 9 x 2/252 = 0.0714 >= 0.05 in every instance
    assert "In 3 of 3 instance(s)" in text and "0.0714" in text
    assert anytime.power_warnings(many, None, "fwlpso", alpha=0.1) == []


# ---- the CD diagram stays inside its figure --------------------------------------------------


@pytest.mark.parametrize("k", [2, 3, 8, 12])
@pytest.mark.parametrize("cd", [0.4, 1.5, 30.0])
def test_cd_diagram_keeps_every_label_and_bar_inside(k, cd):
    rng = np.random.default_rng(k)
    names = [("a_rather_long_method_name_" if i % 3 == 0 else "m") + str(i) for i in range(k)]
    ranks = pd.Series(np.sort(rng.uniform(1, k, k)), index=names)
    fig = stats.plot_cd_diagram(ranks, cd, title="Friedman p = 0.0123, Nemenyi alpha = 0.05")
    FigureCanvasAgg(fig)
    fig.canvas.draw()
    box = fig.bbox
    ax = fig.axes[0]
    artists = ax.texts + ax.lines
    assert len(ax.texts) >= k + 2
    for artist in artists:
        extent = artist.get_window_extent()
        assert extent.x0 >= box.x0 - 0.5 and extent.x1 <= box.x1 + 0.5, artist
        assert extent.y0 >= box.y0 - 0.5 and extent.y1 <= box.y1 + 0.5, artist
    # no two labels overlap
    labels = [t.get_window_extent() for t in ax.texts if "(" in t.get_text()
              and t.get_text().endswith(")") and "CD" not in t.get_text()]
    assert len(labels) == k
    for i, a in enumerate(labels):
        for b in labels[i + 1:]:
            assert not a.overlaps(b)


# ---- the report --------------------------------------------------------------------------------


def test_report_has_the_anytime_and_suite_sections(tmp_path):
    runs = suite_runs()
    rows = []
    for run in runs.itertuples():
        for it in range(4):
            rows.append({"run_key": run.run_key, "experiment": "cmp", "variant": "default",
                         "algorithm": run.algorithm, "problem": run.problem, "seed": run.seed,
                         "iteration": it, "evaluations": 10 * (it + 1),
                         "best": run.best_f + 30 * (3 - it)})
    store = tmp_path / "cmp"
    store.mkdir()
    runs.to_parquet(store / "runs.parquet")
    pd.DataFrame(rows).to_parquet(store / "curves.parquet")
    page = build_report([store], tmp_path / "report").read_text()
    headings = " ".join(re.findall(r"<h[34]>([^<]+)</h[34]>", page))
    for title in ("ECDF", "ERT", "Fixed-budget", "Friedman over instances",
                  "wins/ties/losses"):
        assert title in headings, title
    assert 'id="fig-cmp-ecdf"' in page and 'id="fig-cmp-fixed-budget"' in page
    assert "Warning: " in page and "fewer than 5 runs" in page
    for name in ("targets", "ecdf", "ert", "fixed_budget"):
        assert (tmp_path / "report" / "cmp" / "anytime" / f"{name}.csv").is_file()
    targets = pd.read_csv(tmp_path / "report" / "cmp" / "anytime" / "targets.csv")
    assert set(targets["problem"]) == {"i0", "i1"} and targets["target_index"].max() == 10
    assert 'id="skip-cmp-no-targets"' not in page


@pytest.mark.slow  # a second whole report
def test_report_notes_an_instance_without_targets(tmp_path):
    runs = suite_runs(blocks=2, seeds=5)
    curves = runs.assign(iteration=0, evaluations=10,
                         best=np.where(runs["problem"] == "i1", INF, runs["best_f"]))
    store = tmp_path / "cmp"
    store.mkdir()
    runs.to_parquet(store / "runs.parquet")
    curves.to_parquet(store / "curves.parquet")
    page = build_report([store], tmp_path / "report").read_text()
    assert 'id="skip-cmp-no-targets"' in page and "finite cost on i1" in page
