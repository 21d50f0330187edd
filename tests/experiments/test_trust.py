"""Results you can vouch for: run identity, a verifying store, each run counted once, safe names,
bounded inputs, one-line refusals, the runner's guards, flight safety, workers that end."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from forked import forked_cli
from hydra import compose, initialize_config_dir

from uavbench.algorithms import ALGORITHMS, pso
from uavbench.checks import check_memory, check_n_jobs, check_name
from uavbench.experiments import identity, store
from uavbench.experiments.grid import expand_seeds
from uavbench.experiments.runner import Budget, check_best, run
from uavbench.experiments.seeding import run_rng
from uavbench.experiments.specs import execute, make_specs
from uavbench.paper_figures import stats
from uavbench.paper_figures.report import load_results
from uavbench.paths import configs_dir
from uavbench.problems import Sphere
from uavbench.problems.terrain.dem import resolve_dem

ROOT = Path(__file__).resolve().parents[2]
TINY = ["algorithm=pso", "problem=sphere", "algorithm.params.population_size=10",
        "budget.iterations=3"]


def _specs(tmp_path: Path, *overrides: str) -> list[dict]:
    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        cfg = compose("config", overrides=[*TINY, f"results_dir={tmp_path}", *overrides])
    return make_specs(cfg)


def _cli(*args: str, cwd: Path = ROOT, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "uavbench", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300, **kwargs)


# ---- run identity --------------------------------------------------------------------------


def _package(tmp_path: Path) -> Path:
    root = tmp_path / "pkgs"
    (root / "myopts").mkdir(parents=True)
    (root / "myopts" / "__init__.py").write_text("")
    (root / "myopts" / "helper.py").write_text("SCALE = 1.0\n")
    body = ("from myopts.helper import SCALE\nclass Params: pass\n"
            "def init(p, l, u, r): pass\ndef ask(p, s, r): pass\ndef tell(p, s, X, f): pass\n"
            "def best(s): pass\n")
    (root / "myopts" / "opt_a.py").write_text(body)
    (root / "myopts" / "opt_b.py").write_text(body.replace("from myopts.helper import SCALE\n",
                                                            ""))
    return root


def _fingerprint(module_name: str) -> str:
    from uavbench.algorithms.base import Algorithm

    module = __import__(module_name, fromlist=["x"])
    algorithm = Algorithm(name=module_name, label=module_name, Params=module.Params,
                          init=module.init, ask=module.ask, tell=module.tell, best=module.best)
    identity._module_closure.cache_clear()
    return identity.code_fingerprint(algorithm, ("uavbench.problems.benchmarks",))


def test_editing_one_optimizer_changes_its_fingerprint_only(tmp_path, monkeypatch):
    root = _package(tmp_path)
    monkeypatch.syspath_prepend(str(root))
    a, b = _fingerprint("myopts.opt_a"), _fingerprint("myopts.opt_b")
    helper = root / "myopts" / "helper.py"
    helper.write_text("SCALE = 2.0\n")       # opt_a imports it, opt_b does not
    assert _fingerprint("myopts.opt_a") != a and _fingerprint("myopts.opt_b") == b
    helper.write_text("SCALE = 1.0\n")       # put back as it was: the old identity again
    assert _fingerprint("myopts.opt_a") == a


def test_the_run_key_covers_code_and_data(tmp_path):
    (spec,) = _specs(tmp_path)
    assert spec["code"] and spec["data"] == {}
    assert store.run_key(spec) != store.run_key({**spec, "code": "edited"})
    assert store.run_key(spec) != store.run_key({**spec, "data": {"dem.npy": "other"}})
    others = {identity.code_fingerprint(ALGORITHMS[k], ("uavbench.problems.benchmarks",))
              for k in ("pso", "de", "ga")}
    assert len(others) == 3   # each optimizer's own code


def test_another_dem_under_the_same_name_gets_another_key(tmp_path):
    dem = tmp_path / "mine.npy"
    np.save(dem, np.full((60, 60), 10.0))
    scenario = {"kind": "terrain", "name": "mine", "dem": str(dem), "start": [5, 5, 150],
                "end": [50, 50, 150], "threats": [[30, 10, 3]], "cost": "spso",
                "encoding": "cartesian", "data_dir": None}
    from omegaconf import OmegaConf

    def key() -> tuple[str, dict]:
        cfg = OmegaConf.create({"algorithm": {"name": "pso", "encoding": "cartesian",
                                              "params": {"population_size": 10}},
                                "problem": scenario, "budget": {"iterations": 2,
                                                                "evaluations": None},
                                "seed": 0, "results_dir": str(tmp_path)})
        (spec,) = make_specs(cfg)
        return store.run_key(spec), spec["data"]

    first, data = key()
    assert list(data) == ["mine.npy"]
    time.sleep(0.01)
    np.save(dem, np.full((60, 60), 11.0))
    assert key()[0] != first
    np.save(dem, np.full((60, 60), 10.0))
    assert key()[0] == first


def test_a_known_dem_name_with_other_content_is_refused(tmp_path):
    fake = tmp_path / "ChrismasTerrain.tif"
    shutil.copy(Path(__file__), fake)
    with pytest.raises(ValueError, match=r"not the known ChrismasTerrain.tif \(sha256 [0-9a-f]{64}"
                                         r", expected 481f16ef"):
        resolve_dem(fake)


def test_force_recomputes_and_the_numbers_stay(tmp_path):
    (spec,) = _specs(tmp_path)
    row, cached = execute(spec)
    assert not cached and execute(spec)[1]
    (forced,) = _specs(tmp_path, "+force=true")
    again, cached = execute(forced)
    assert not cached and again["best_f"] == row["best_f"] and again["run_key"] == row["run_key"]


# ---- a store that verifies ---------------------------------------------------------------


@pytest.mark.parametrize("damage", ["truncate_summary", "empty_curve", "delete_curve",
                                    "empty_json", "delete_summary", "delete_manifest"])
def test_a_damaged_run_is_not_done_and_is_recomputed(tmp_path, damage):
    (spec,) = _specs(tmp_path)
    row, _ = execute(spec)
    directory = store.run_dir(tmp_path, spec)
    summary, curve = directory / "summary.json", directory / "curve.parquet"
    {"truncate_summary": lambda: summary.write_text(summary.read_text()[:40]),
     "empty_curve": lambda: curve.write_bytes(b""),
     "delete_curve": curve.unlink,
     "empty_json": lambda: summary.write_text("{}"),
     "delete_summary": summary.unlink,
     "delete_manifest": (directory / store.MANIFEST).unlink}[damage]()
    assert store.verify(directory) is not None and not store.is_done(directory)
    lines: list[str] = []
    runs, _ = store.collect(tmp_path / "single", write=False, report=lines.append)
    assert runs.empty and len(lines) == 1 and directory.name in lines[0]
    again, cached = execute(spec)    # recomputed in place (no "Directory not empty")
    assert not cached and again["best_f"] == row["best_f"] and store.is_done(directory)


def test_collect_skips_foreign_entries_and_cleans_leftovers(tmp_path):
    (spec,) = _specs(tmp_path)
    execute(spec)
    runs_dir = tmp_path / "single" / "runs"
    (runs_dir / "stray").mkdir()
    (runs_dir / "notes.txt").write_text("hello")
    dead = subprocess.Popen(["true"])
    dead.wait()
    leftover = runs_dir / f".tmp-x__y__default__seed0__abc-{dead.pid}-q1w2"
    leftover.mkdir()
    lines: list[str] = []
    runs, curves = store.collect(tmp_path / "single", report=lines.append)
    assert len(runs) == 1 and len(curves) == 4
    assert sorted(line.split(":")[0].rsplit("/", 1)[-1] for line in lines) == ["notes.txt",
                                                                              "stray"]
    assert not leftover.exists()


def test_a_live_claim_is_left_to_its_owner_and_a_stale_one_taken_over(tmp_path):
    (spec,) = _specs(tmp_path)
    directory = store.run_dir(tmp_path, spec)
    owner = subprocess.Popen(["sleep", "60"])
    try:
        directory.parent.mkdir(parents=True)
        claim = directory.parent / f"{store.CLAIM_PREFIX}{directory.name}"
        claim.write_text(json.dumps({"pid": owner.pid, "host": os.uname().nodename,
                                     "time": time.time()}))
        assert execute(spec) == (None, False) and not directory.exists()
    finally:
        owner.kill()
        owner.wait()
    row, cached = execute(spec)
    assert row is not None and not cached and not claim.exists()


def test_result_files_get_the_users_umask(tmp_path):
    done = subprocess.run([sys.executable, "-m", "uavbench", "run", *TINY,
                           f"results_dir={tmp_path}"], cwd=ROOT, capture_output=True, text=True,
                          timeout=300, preexec_fn=lambda: os.umask(0o022))
    assert done.returncode == 0, done.stderr
    (directory,) = (tmp_path / "single" / "runs").iterdir()
    assert directory.stat().st_mode & 0o777 == 0o755
    assert {p.stat().st_mode & 0o777 for p in directory.iterdir()} == {0o644}


# ---- statistics count each run once ----------------------------------------------------------


def _table() -> pd.DataFrame:
    rng = np.random.default_rng(3)
    rows = [{"run_key": f"{a}{s}", "algorithm": a, "problem": "p", "variant": "default",
             "seed": s, "best_f": float(rng.normal(10 if a == "a" else 10.6, 1))}
            for a in ("a", "b") for s in range(10)]
    return pd.DataFrame(rows)


def test_repeated_rows_count_once_and_a_clash_is_refused(tmp_path):
    table = _table()
    doubled = pd.concat([table, table], ignore_index=True)
    once = stats.pairwise_tests(stats.dedupe_runs(table), reference="a")
    twice = stats.pairwise_tests(stats.dedupe_runs(doubled), reference="a")
    assert once["p_value"].tolist() == twice["p_value"].tolist()
    assert stats.pairwise_tests(doubled, reference="a")["p_value"].iloc[0] < once["p_value"].iloc[0]
    clash = doubled.copy()
    clash.loc[len(table), "best_f"] += 1.0
    with pytest.raises(ValueError, match="appears with different best_f"):
        stats.dedupe_runs(clash)
    for name in ("one", "two"):
        table.to_parquet(tmp_path / f"runs_{name}.parquet")
    (tmp_path / "d").mkdir()
    table.assign(experiment="e").to_parquet(tmp_path / "d" / "runs.parquet")
    runs, _ = load_results([tmp_path / "d", tmp_path / "d"])
    assert len(runs) == len(table)


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
def test_stats_refuses_mixed_variants_minus_inf_and_booleans(tmp_path):
    mixed = pd.concat([_table(), _table().assign(variant="spherical",
                                                 run_key=lambda t: t["run_key"] + "s")])
    path = tmp_path / "mixed.csv"
    mixed.to_csv(path, index=False)
    done = _cli("stats", str(path), "--reference", "a", "--block", "problem")
    assert done.returncode == 2 and "mixes variants" in done.stderr
    assert _cli("stats", str(path), "--reference", "a", "--variant", "spherical").returncode == 0
    for bad in (-np.inf, True):
        table = _table().astype({"best_f": object})
        table.loc[3, "best_f"] = bad
        with pytest.raises(ValueError, match=r"row 3 \(run_key a3\)"):
            stats.cost_values(table, "best_f")


# ---- safe names and bounded inputs -------------------------------------------------------


@pytest.mark.parametrize("override", ["experiment_name=../../x", "experiment_name=/tmp/abs",
                                      "variant=../v", "problem.name=../p", "+force=maybe"])
def test_names_that_lead_out_and_bad_fields_are_refused_before_a_run(tmp_path, override):
    with pytest.raises(ValueError, match="expected"):
        _specs(tmp_path / "r", override)
    assert not (tmp_path / "r").exists() and not (tmp_path / "x").exists()


def test_seeds_memory_and_n_jobs_are_bounded():
    assert expand_seeds([0, 2**63 - 1]) == [0, 2**63 - 1]
    for bad in ([2**64], [-1], {"start": 0, "stop": 2**64}):
        with pytest.raises(ValueError, match=r"\[0, 2\*\*63 - 1\]"):
            expand_seeds(bad)
    with pytest.raises(ValueError, match="seed"):
        run_rng(2**64, "pso", "sphere")
    with pytest.raises(ValueError, match=r"needs about .* GiB"):
        check_memory("algorithm pso", 10**12, 30, 150)
    check_memory("algorithm pso", 500, 30, 150)
    for bad in (0, -2, "abc", 1.5, True):
        with pytest.raises(ValueError, match="n_jobs"):
            check_n_jobs(bad)
    with pytest.raises(ValueError, match="one path component"):
        check_name("x", "name", "a/../b")


# ---- the runner guards the contract --------------------------------------------------------


@dataclass(frozen=True)
class _Odd(Sphere):
    mode: str = "minus_inf"
    name: str = field(default="odd")

    def evaluate(self, X):
        f = super().evaluate(X)
        if self.mode == "minus_inf":
            return np.where(f < 5, -np.inf, f)
        if self.mode == "complex":
            return f + 1j
        if self.mode == "writes":
            X[:] = 0.0            # a problem that writes into its input
            return f
        return f


@pytest.mark.parametrize(("mode", "message"), [("minus_inf", "NaN or -inf"),
                                               ("complex", "real costs")])
def test_minus_inf_and_complex_costs_are_refused(mode, message):
    with pytest.raises(ValueError, match=message):
        run(pso.ALGORITHM, pso.Params(population_size=20), _Odd(dim=3, mode=mode),
            Budget(iterations=3), np.random.default_rng(0))


def test_a_problem_writing_into_x_cannot_corrupt_the_stored_best():
    problem = _Odd(dim=3, mode="writes")
    for key in ("pso", "fwlpso"):
        algorithm = ALGORITHMS[key]
        params = algorithm.Params(population_size=20, **({"elite_count": 5}
                                                          if key == "fwlpso" else {}))
        result = run(algorithm, params, problem, Budget(iterations=4), np.random.default_rng(1))
        assert float(Sphere(dim=3).evaluate(result.best_x[None])[0]) == result.best_f
        check_best(Sphere(dim=3), result.best_x, result.best_f)
    with pytest.raises(ValueError, match="costs .* not the reported best_f"):
        check_best(Sphere(dim=3), np.ones(3), 0.5)


def test_bounds_that_do_not_match_dim_are_refused():
    @dataclass(frozen=True)
    class Wrong(Sphere):
        @property
        def bounds(self):
            return np.zeros(7), np.ones(7)

    with pytest.raises(ValueError, match=r"bounds have shapes \(7,\) and \(7,\), expected \(5,\)"):
        run(pso.ALGORITHM, pso.Params(population_size=10), Wrong(dim=5), Budget(iterations=2),
            np.random.default_rng(0))


# ---- one clear line, and flight safety -------------------------------------------------------


def _facade_dir(tmp_path: Path, rows: list[dict] | None = None) -> Path:
    directory = tmp_path / "facade_result"
    directory.mkdir(exist_ok=True)
    if rows is None:
        y = np.linspace(1, 99, 11)
        rows = [{"uav": 1, "k": k, "x": 10.0, "y": float(v), "z": 5.0} for k, v in enumerate(y)]
    pd.DataFrame(rows, columns=["uav", "k", "x", "y", "z"]).to_csv(directory / "paths.csv",
                                                                  index=False)
    scene = {"scene": {"lower": [0, 0, 0], "upper": [30, 100, 35]}}
    (directory / "facade.json").write_text(json.dumps(scene))
    return directory


def _with(rows: list[dict], index: int, **change) -> list[dict]:
    rows = [dict(r) for r in rows]
    rows[index].update(change)
    return rows


GOOD = [{"uav": 1, "k": k, "x": 10.0, "y": 1.0 + 9.8 * k, "z": 5.0} for k in range(11)]
MISSIONS = [
    (["--altitude-offset", "-100"], GOOD, "--min-height"),
    (["--altitude-offset", "nan"], GOOD, "--altitude-offset"),
    (["--speed", "1e9"], GOOD, "--speed"),
    (["--speed", "0"], GOOD, "--speed"),
    ([], _with(GOOD, 3, x=float("nan")), "finite"),
    ([], _with(GOOD, 3, y=float("inf")), "finite"),
    ([], _with(GOOD, 3, x=1e30), "outside the scene"),
    ([], _with(GOOD, 3, z=-1.0), "outside the scene"),
    ([], _with(GOOD, 3, k=2), "duplicate"),
    ([], _with(GOOD, 3, k=2.5), "integer"),
    ([], [], "no rows"),
]


@pytest.mark.parametrize(("args", "rows", "message"), MISSIONS)
def test_export_mission_refuses_unsafe_missions_and_writes_nothing(tmp_path, args, rows,
                                                                   message):
    directory = _facade_dir(tmp_path, rows)
    out = tmp_path / "missions"
    done = forked_cli("export-mission", str(directory), "--out", str(out), *args, cwd=tmp_path)
    assert done.returncode == 2, done.stdout
    assert message in done.stderr and len(done.stderr.strip().splitlines()) == 1
    assert "Traceback" not in done.stderr and not out.exists()


def test_tracking_error_refuses_bad_fixes_and_prints_strict_json(tmp_path):
    directory = _facade_dir(tmp_path)
    origin = (-33.87658617, 151.19252566)
    log = pd.DataFrame({"time": [0.0, 1.0], "lat": [origin[0]] * 2, "lon": [origin[1]] * 2,
                        "alt": [5.0, 5.0]})
    log.to_csv(tmp_path / "log.csv", index=False)
    done = _cli("tracking-error", str(directory), str(tmp_path / "log.csv"))
    assert done.returncode == 0, done.stderr
    assert set(json.loads(done.stdout)) == {"uav", "count", "mean", "max", "rms"}
    for column, value in (("lat", 500.0), ("lon", float("nan"))):
        log.assign(**{column: value}).to_csv(tmp_path / "bad.csv", index=False)
        done = _cli("tracking-error", str(directory), str(tmp_path / "bad.csv"))
        assert done.returncode == 2 and column in done.stderr and done.stdout == ""
        assert len(done.stderr.strip().splitlines()) == 1


CLI_REFUSALS = [
    ("run", "algorithm=nosuch"), ("run", "problem=nowhere"), ("run", "seed=-1"),
    ("run", "seed=18446744073709551616"), ("run", "algorithm.params.population_size=-5"),
    ("run", "algorithm.params.population_size=1000000000000"), ("run", "budget.iterations=0"),
    ("run", "experiment_name=../../x"), ("run", "sweep.nosuch=1"),
    ("run", "experiment=facade", "game.certificate=false"),
    ("sweep", "n_jobs=abc"), ("sweep", "n_jobs=0"), ("sweep", "sweep.seeds=[1,1]"),
    ("sweep", "sweep.algorithms=[pso,nosuch]"), ("sweep", "problem.dem=nowhere.tif"),
    ("report", "/nonexistent/dir"), ("stats", "/nonexistent.csv"),
    ("evaluate", "--scenario", "e1", "--waypoints", "/nonexistent.csv"),
    ("collect", "/nonexistent"), ("nosuchverb",),
]


@pytest.mark.parametrize("args", CLI_REFUSALS, ids=lambda a: " ".join(a))
def test_every_cli_refusal_is_one_line_exit_2_without_a_traceback(tmp_path, args):
    extra = [f"results_dir={tmp_path}"] if args[0] in ("run", "sweep") else []
    done = forked_cli(*args, *extra, cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "error" in lines[0] and "Traceback" not in done.stderr, lines
    assert not list(tmp_path.glob("*/runs/*"))


# ---- workers end with their sweep ----------------------------------------------------------


def _children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_killing_the_sweep_ends_its_workers(tmp_path):
    sweep = subprocess.Popen([sys.executable, "-m", "uavbench", "sweep",
                              "sweep.algorithms=[pso,fwlpso]", "sweep.problems=[sphere]",
                              "sweep.seeds={start: 0, stop: 400}", "budget.iterations=30",
                              "n_jobs=2", "progress=false", f"results_dir={tmp_path}"],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    runs = tmp_path / "single" / "runs"
    deadline = time.time() + 300
    while time.time() < deadline and len(list(runs.glob("*/summary.json"))) < 4:
        time.sleep(0.1)
    workers = [p for p in _children(sweep.pid)
               if "python" in Path(f"/proc/{p}/cmdline").read_bytes().decode(errors="ignore")]
    assert workers, "the sweep must have started its workers"
    os.kill(sweep.pid, signal.SIGKILL)
    sweep.wait()
    deadline = time.time() + 15
    while time.time() < deadline and any(Path(f"/proc/{p}").exists() for p in workers):
        time.sleep(0.2)
    assert _alive(workers) == []


def _alive(pids: list[int]) -> list[int]:
    """The processes among ``pids`` that still run (a zombie has ended)."""
    return [p for p in pids if Path(f"/proc/{p}").exists()
            and "Z" not in Path(f"/proc/{p}/stat").read_text().rsplit(")", 1)[1].split()[0]]


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a process group's Ctrl-C")
def test_ctrl_c_ends_the_sweep_and_its_workers_with_one_line_and_the_sweep_resumes(tmp_path):
    args = [sys.executable, "-m", "uavbench", "sweep", "sweep.algorithms=[pso,fwlpso]",
            "sweep.problems=[sphere]", "sweep.seeds={start: 0, stop: 2000}",
            "budget.iterations=300", "n_jobs=2", "progress=false", f"results_dir={tmp_path}"]
    sweep = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True, start_new_session=True,  # its own group, as a shell's
                             preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    runs = tmp_path / "single" / "runs"
    deadline = time.time() + 300
    while time.time() < deadline and len(list(runs.glob("*/summary.json"))) < 4:
        time.sleep(0.1)
    workers = _children(sweep.pid)
    assert workers, "the sweep must have started its workers"
    os.killpg(sweep.pid, signal.SIGINT)  # Ctrl-C: the terminal signals the whole group
    started = time.time()
    _, err = sweep.communicate(timeout=60)
    assert time.time() - started < 15  # not the rest of the 4,000 runs
    assert sweep.returncode == 130 and "Traceback" not in err, err
    assert err.strip().splitlines() == ["uavbench sweep: interrupted; the finished runs are "
                                        "stored, and the same command resumes after them"]
    time.sleep(0.5)
    assert _alive(workers) == []
    finished = sum(store.is_done(path) for path in runs.iterdir())
    assert finished >= 4
    plan = _cli(*args[3:], "dry_run=true", cwd=ROOT)
    assert f"4000 runs in 2 cells ({finished} already done)" in plan.stdout, plan.stdout


def test_runs_of_other_code_are_kept_on_disk_but_left_out_of_the_tables(tmp_path):
    (spec,) = _specs(tmp_path)
    row, _ = execute(spec)
    time.sleep(1.1)                      # "created" has a resolution of one second
    edited = {**spec, "code": "an-edited-optimizer"}
    newer, cached = execute(edited)
    assert not cached and len(list((tmp_path / "single" / "runs").iterdir())) == 2
    lines: list[str] = []
    runs, curves = store.collect(tmp_path / "single", report=lines.append)
    assert runs["run_key"].tolist() == [row["run_key"]]     # the code installed now
    assert set(curves["run_key"]) == {row["run_key"]}
    assert len(lines) == 1 and "left out 1 run" in lines[0]
    newest, _ = store.collect(tmp_path / "single", write=False, fingerprint="any",
                              report=lines.append)
    assert newest["run_key"].tolist() == [newer["run_key"]]
