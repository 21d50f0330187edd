"""The generated instance suite: generator, frozen listing, feasibility proofs, CLI, configs."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from hydra import compose, initialize_config_dir
from omegaconf import OmegaConf

from uavbench.experiments.grid import check_grid
from uavbench.paths import configs_dir
from uavbench.problems.terrain import generator as gen
from uavbench.problems.terrain import suite as S
from uavbench.problems.terrain.problem import make_problem
from uavbench.problems.terrain.suite_cli import draw, main, proof_costs

LOCAL = [i for i in S.suite() if not S.needs_download(i)]
# a change of these hashes without a GENERATOR_VERSION bump is a bug: bump it, then re-pin
PINNED = {
    "g1-smooth-sparse-k10-0": "8370c729f32c2b3accfaef4ca3abbdef944b15c4389892df67e53d825eab5fec",
    "g1-rough-dense-k20-2": "9878f86bb61d1273877c38778c2ad6e9c55baae2df18b1564e3f096d9a242dc4",
    "g1-jacksboro-sparse-k20-1": "a74617e20a0d49bf0745389e9e3906a79c29d712226c9da71cb8f88017829de1",
    "g1-christmas2-dense-k10-1": "947ad8c5d793e3db7b7a1bfbf47dd2ce5513d12e06cec9f78c6436f4fd32e18f",
}
ROUGH_2_HEIGHTMAP = "cbdcff85de75bd8a2ca07eccf1ed11027b6fc712f6c46f6306d3c600e5e6b07e"


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uavbench", *args], capture_output=True,
                          text=True, timeout=300)


# ---- the generator ----------------------------------------------------------------------------


def test_heightmap_is_seeded_and_scaled():
    kind = gen.Fractal(roughness=0.6, relief=300.0, base=20.0, exponent=5)
    a = gen.fractal_heightmap(kind, np.random.default_rng(3))
    b = gen.fractal_heightmap(kind, np.random.default_rng(3))
    c = gen.fractal_heightmap(kind, np.random.default_rng(4))
    assert a.shape == (33, 33) and np.array_equal(a, b) and not np.array_equal(a, c)
    assert a.min() == 20.0 and a.max() == pytest.approx(320.0)


def test_roughness_makes_rougher_terrain():
    def mean_slope(roughness: float) -> float:
        H = gen.fractal_heightmap(gen.Fractal(roughness=roughness, exponent=7),
                                  np.random.default_rng(0))
        return float(np.abs(np.diff(H, axis=1)).mean())

    assert mean_slope(0.75) > 2 * mean_slope(0.35)


@pytest.mark.parametrize("field, value", [("roughness", 1.0), ("relief", 0.0), ("exponent", 1)])
def test_bad_fractal_is_refused(field, value):
    with pytest.raises(ValueError, match=field):
        gen.Fractal(**{field: value})


def test_generated_dem_pinned_and_versioned():
    H = gen.generated_dem(gen.generated_name("rough", 2))
    assert H.shape == (257, 257) and not H.flags.writeable
    assert gen.array_sha256(H) == ROUGH_2_HEIGHTMAP
    with pytest.raises(ValueError, match="version"):
        gen.generated_dem(f"generated:{gen.GENERATOR_VERSION + 1}:rough:2")
    with pytest.raises(ValueError, match="unknown procedural kind"):
        gen.generated_dem(f"generated:{gen.GENERATOR_VERSION}:volcanic:2")


def test_a_wall_of_threats_has_no_path():
    shape = (200, 200)
    wall = np.array([[100.0, y, 12.0] for y in range(0, 201, 20)])   # across the whole map
    assert gen.find_path(shape, np.array([20.0, 100.0]), np.array([180.0, 100.0]), wall) is None
    gap = wall[np.abs(wall[:, 1] - 100.0) > 25]                       # a gap at y = 100
    line = gen.find_path(shape, np.array([20.0, 100.0]), np.array([180.0, 100.0]), gap)
    assert line is not None
    pairs = zip(line[:-1], line[1:], strict=True)
    assert all(gen.segments_clear(a, b[None], gap, 2.0)[0] for a, b in pairs)


def test_spread_keeps_the_polyline():
    line = np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 30.0]])
    points = gen.spread(line, 4)
    assert points.shape == (4, 2)
    assert [10.0, 0.0] in points.tolist()                  # the corner is kept
    assert np.all((points[:, 0] == 10.0) | (points[:, 1] == 0.0))   # all on the polyline
    with pytest.raises(ValueError, match="corners"):
        gen.spread(np.array([[0.0, 0.0], [1, 0], [1, 1], [2, 1], [2, 2.0]]), 2)


@pytest.mark.parametrize("instance", S.suite()[::7], ids=lambda i: i.name)
def test_layout_rules_hold(instance):
    scale = min(instance.shape)
    t = instance.threats
    for point in (instance.start, instance.end):
        gap = np.sqrt(((t[:, :2] - point[:2]) ** 2).sum(axis=1))
        assert (gap >= t[:, 2] + S.RULES.safe_radius * scale).all()   # safe discs
    d = np.sqrt(((t[:, None, :2] - t[None, :, :2]) ** 2).sum(axis=2))
    apart = d >= t[:, None, 2] + t[None, :, 2] + S.DENSITIES[instance.density].gap * scale
    assert apart[~np.eye(len(t), dtype=bool)].all()                  # kept apart
    # opposite sides: start and end are across the map on one axis
    across = np.abs(instance.end[:2] - instance.start[:2]) / (np.array(instance.shape[::-1]) - 1)
    assert across.max() >= 1 - 2 * S.RULES.side_margin - 0.01   # coordinates: 0.1-cell grid
    # the straight line is blocked, so no instance is solved by the direct path
    assert not gen.segments_clear(instance.start[:2], instance.end[None, :2], t, 0.0)[0]
    lo, hi = S.DENSITIES[instance.density].count
    assert lo <= len(t) <= hi


# ---- the frozen suite ------------------------------------------------------------------------


def test_at_least_48_distinct_instances():
    names = S.suite_names()
    hashes = [i.sha256 for i in S.suite()]
    assert len(names) >= 48 and len(set(names)) == len(names) and len(set(hashes)) == len(hashes)
    assert {i.waypoints for i in S.suite()} == {10, 20}
    assert {i.terrain for i in S.suite()} == set(S.TERRAINS)


def test_pinned_hashes():
    for name, digest in PINNED.items():
        assert S.get_instance(name).sha256 == digest, name


def test_listing_is_identical_in_process_and_in_two_subprocesses():
    text = S.listing()
    lines = text.splitlines()
    assert len(lines) == len(S.suite())
    assert all(len(line.split()) == 2 and len(line.split()[1]) == 64 for line in lines)
    first, second = _cli("suite", "list"), _cli("suite", "list")
    assert first.returncode == 0, first.stderr
    assert first.stdout == second.stdout == text + "\n"


def test_real_dem_shapes_are_the_files(data_dir):
    from uavbench.problems.terrain.dem import embedded_dem, resolve_dem

    for kind, (dem, shape) in S.REAL_DEMS.items():
        H = embedded_dem() if dem == "jacksboro" else resolve_dem(dem, data_dir)
        assert H.shape == shape, kind


@pytest.mark.parametrize("instance", LOCAL, ids=lambda i: i.name)
def test_every_local_instance_has_a_feasible_path(instance):
    costs = proof_costs(instance)
    assert all(np.isfinite(v) and v > 0 for v in costs.values()), costs
    # the proof path's K waypoints are the problem's search vector, inside its bounds
    lower, upper = instance.problem().bounds
    x = instance.proof_vector()
    assert x.shape == lower.shape and (lower <= x).all() and (x <= upper).all()


def test_every_christmas_instance_has_a_feasible_path(data_dir):
    for instance in S.suite():
        if S.needs_download(instance):
            costs = proof_costs(instance, str(data_dir))
            assert all(np.isfinite(v) for v in costs.values()), (instance.name, costs)


def test_a_blocked_path_is_infeasible():
    """The proof is not vacuous: the straight line through the blocker costs +inf."""
    instance = S.get_instance("g1-jacksboro-dense-k10-0")
    problem = instance.problem()
    t = np.linspace(0, 1, instance.waypoints + 2)[1:-1, None]
    straight = instance.start + (instance.end - instance.start) * t
    assert np.isinf(problem.evaluate(straight.reshape(1, -1))[0])


# ---- problem configs, grid, CLI --------------------------------------------------------------


def test_make_problem_builds_an_instance_and_refuses_conflicts():
    instance = S.get_instance("g1-smooth-dense-k20-1")
    problem = make_problem(suite=instance.name)
    assert problem.name == instance.name and problem.waypoints == 20 and problem.dim == 60
    assert np.array_equal(problem.scenario.threats, instance.threats)
    with pytest.raises(ValueError, match="fixed by suite instance"):
        make_problem(suite=instance.name, waypoints=10)
    with pytest.raises(ValueError, match="unknown suite instance 'g1-nope'"):
        make_problem(suite="g1-nope")


def test_check_grid_knows_suite_names():
    grid = {"algorithms": ["pso"], "problems": ["e1", "g1-rough-sparse-k10-2"], "seeds": [0]}
    check_grid(grid)
    with pytest.raises(ValueError, match="g1-rough-sparse-k99-2"):
        check_grid({**grid, "problems": ["g1-rough-sparse-k99-2"]})


def test_a_composed_instance_matches_the_retargeted_one():
    S.register_configs()
    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        a = compose("config", overrides=["problem=g1-smooth-sparse-k10-0", "problem.cost=paper"])
        b = compose("config", overrides=["problem=g1-christmas1-dense-k20-2"])
    moved = S.retarget(a, "g1-christmas1-dense-k20-2")
    got = OmegaConf.to_container(moved.problem, resolve=True)
    assert got == {**OmegaConf.to_container(b.problem, resolve=True), "cost": "paper"}


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
def test_uavbench_run_on_an_instance(tmp_path):
    done = _cli("run", "problem=g1-rough-dense-k10-1", "algorithm=pso", "budget.iterations=2",
                "algorithm.params.population_size=20", "initialisation.max_redraws=0",
                f"results_dir={tmp_path}")
    assert done.returncode == 0, done.stderr
    assert "pso on g1-rough-dense-k10-1 seed 0" in done.stdout
    assert "after 60 evaluations" in done.stdout   # 20 initial + 2 iterations of 20


def test_suite_show_writes_a_png(tmp_path):
    out = tmp_path / "show.png"
    assert main(["show", "g1-jacksboro-dense-k20-0", "--out", str(out)]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and out.stat().st_size > 20_000
    fig = draw(S.get_instance("g1-jacksboro-dense-k20-0"))
    assert len(fig.axes[0].patches) == len(S.get_instance("g1-jacksboro-dense-k20-0").threats)


def test_suite_show_refuses_an_unknown_name(tmp_path, capsys):
    assert main(["show", "g1-nope", "--out", str(tmp_path / "x.png")]) == 2
    assert "unknown suite instance 'g1-nope'" in capsys.readouterr().err


def test_load_scenario_knows_instances():
    """Fig. 4 of a report (paper_figures.paths.load_top_view) draws suite instances too."""
    from uavbench.problems.terrain.scenario import load_scenario

    instance = S.get_instance("g1-rough-sparse-k20-0")
    scenario = load_scenario(instance.name)
    assert scenario.dem == instance.dem and np.array_equal(scenario.threats, instance.threats)


def test_names_and_dems_without_layouts_match_the_suite():
    """The config nodes and the name check come from ``_dems`` (no layout drawn): the same
    names, in the same order, with the same dem fields as the drawn suite."""
    assert list(S._dems().items()) == [(i.name, i.dem) for i in S.suite()]
    assert S.is_instance("g1-rough-dense-k20-2") and not S.is_instance("g1-rough-dense-k99-2")
    assert not S.is_instance("s1")


def test_suite_nodes_are_stored_only_when_a_command_names_an_instance():
    from uavbench.experiments.hydra_app import names_suite_instances

    assert names_suite_instances(["problem=g1-rough-dense-k10-1", "algorithm=pso"])
    assert names_suite_instances(["sweep.problems=[e1,g1-smooth-sparse-k10-0]"])
    assert names_suite_instances(["experiment=suite_smoke"])    # its sweep lists instances
    assert names_suite_instances(["experiment=table2,suite_smoke"])  # a multirun's choices
    assert not names_suite_instances(["experiment=table2", "problem=s1"])
    assert not names_suite_instances(["problem=g1-rough-dense-k99-1"])  # no such instance


@pytest.mark.slow  # plans suite sweeps of many instances
def test_sweeps_of_instances_still_plan(tmp_path):
    """Instances named in an experiment's file or in an override of the grid's problems are
    planned: their config nodes are stored before the cells are composed."""
    done = _cli("sweep", "experiment=suite_smoke", "dry_run=true", f"results_dir={tmp_path}")
    assert done.returncode == 0, done.stderr
    assert "g1-rough-dense-k20-1" in done.stdout
    done = _cli("sweep", "experiment=table2", "sweep.problems=[g1-smooth-sparse-k10-0]",
                "sweep.algorithms=[pso]", "dry_run=true", f"results_dir={tmp_path}")
    assert done.returncode == 0, done.stderr
    assert "g1-smooth-sparse-k10-0" in done.stdout and "50 seeds" in done.stdout


def test_suite_list_into_a_reader_that_stops_early_exits_0(tmp_path):
    import subprocess

    # the reader has closed the pipe before the listing is written: EPIPE at the write
    out = subprocess.run(["bash", "-o", "pipefail", "-c",
                          "uavbench suite list | (exec 0<&-; sleep 0.5)"],
                         capture_output=True, text=True, timeout=120, cwd=tmp_path)
    assert out.returncode == 0, out.stderr[-2000:]
    assert "Traceback" not in out.stderr
