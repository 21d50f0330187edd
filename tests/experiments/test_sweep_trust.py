"""The sweep and its store, second round: the table is the checkout's, copies are recomputed,
libraries are in the run key, narrowed grids plan, refusals are one line, planners and
hanging runs end, and the cold start says what it does."""

from __future__ import annotations

import json
import multiprocessing
import os
import shutil
import signal
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from forked import forked_cli
from hydra import compose, initialize_config_dir

from uavbench.algorithms import plugins
from uavbench.experiments import collect, identity, store, sweep, warmup
from uavbench.experiments.hydra_app import rewrite
from uavbench.experiments.specs import execute, make_specs
from uavbench.paths import configs_dir

ROOT = Path(__file__).resolve().parents[2]
TINY = ["algorithm=pso", "problem=sphere", "algorithm.params.population_size=10",
        "budget.iterations=3"]


def _specs(tmp_path: Path, *overrides: str, seeds: list[int] | None = None) -> list[dict]:
    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        cfg = compose("config", overrides=[*TINY, f"results_dir={tmp_path}", *overrides])
    return make_specs(cfg, seeds)


def _plan(tmp_path: Path, *overrides: str, notes: list[str] | None = None) -> list[dict]:
    args = rewrite([f"results_dir={tmp_path}", *overrides])
    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        return sweep.plan(compose("config", overrides=args), args, notes=notes)


# ---- the table is the checkout's -------------------------------------------------------------


def _two_codes(tmp_path: Path) -> tuple[dict, dict]:
    """A run of today's code, then (newer) the same config's run under another code
    fingerprint: the store after an edit, a rerun and a checkout back."""
    (spec,) = _specs(tmp_path)
    current, _ = execute(spec)
    time.sleep(1.1)                      # "created" has a resolution of one second
    edited, cached = execute({**spec, "code": "0123456789abcdef"})
    assert not cached and edited["run_key"] != current["run_key"]
    return current, edited


def test_the_table_shows_the_run_of_the_code_installed_now(tmp_path):
    current, edited = _two_codes(tmp_path)
    lines: list[str] = []
    runs, curves = store.collect(tmp_path / "single", report=lines.append)
    assert runs["run_key"].tolist() == [current["run_key"]]       # not the newest
    assert set(curves["run_key"]) == {current["run_key"]}
    assert len(lines) == 1 and "left out 1 run" in lines[0] and "--fingerprint any" in lines[0]
    table = pd.read_parquet(tmp_path / "single" / "runs.parquet")
    assert table["run_key"].tolist() == [current["run_key"]]
    newest, _ = store.collect(tmp_path / "single", write=False, fingerprint="any")
    assert newest["run_key"].tolist() == [edited["run_key"]]
    named, _ = store.collect(tmp_path / "single", write=False, fingerprint="0123456789")
    assert named["run_key"].tolist() == [edited["run_key"]]
    with pytest.raises(ValueError, match="no run of .* has it"):
        store.collect(tmp_path / "single", write=False, fingerprint="ffffff")
    with pytest.raises(ValueError, match="expected current, any or a code fingerprint"):
        store.collect(tmp_path / "single", write=False, fingerprint="newest")


@pytest.mark.slow  # two terrain runs on maps built for them
def test_the_table_follows_the_data_installed_now(tmp_path):
    from omegaconf import OmegaConf

    dem = tmp_path / "mine.npy"
    scenario = {"kind": "terrain", "name": "mine", "dem": str(dem), "start": [5, 5, 150],
                "end": [50, 50, 150], "threats": [[30, 10, 3]], "cost": "spso",
                "encoding": "cartesian", "data_dir": None}

    def run_on(height: float) -> str:
        np.save(dem, np.full((60, 60), height))
        cfg = OmegaConf.create({"algorithm": {"name": "pso", "encoding": "cartesian",
                                              "params": {"population_size": 10}},
                                "problem": scenario, "budget": {"iterations": 2,
                                                                "evaluations": None},
                                "seed": 0, "results_dir": str(tmp_path)})
        (spec,) = make_specs(cfg)
        return execute(spec)[0]["run_key"]

    first = run_on(10.0)
    time.sleep(1.1)
    second = run_on(11.0)          # another map under the same name, newer
    np.save(dem, np.full((60, 60), 10.0))    # the first map back
    runs, _ = store.collect(tmp_path / "single", write=False, report=lambda line: None)
    assert runs["run_key"].tolist() == [first]
    assert store.collect(tmp_path / "single", write=False, fingerprint="any",
                         report=lambda line: None)[0]["run_key"].tolist() == [second]
    dem.rename(tmp_path / "elsewhere.npy")   # the map not found from here: code alone, said
    lines: list[str] = []
    runs, _ = store.collect(tmp_path / "single", write=False, report=lines.append)
    assert runs["run_key"].tolist() == [second]          # the newest of the config's runs
    assert any("cannot be found from here" in line for line in lines)


def test_collect_cli_takes_a_fingerprint(tmp_path):
    current, edited = _two_codes(tmp_path)
    assert collect.main([str(tmp_path / "single"), "--fingerprint", "any"]) == 0
    assert pd.read_parquet(tmp_path / "single" / "runs.parquet")["run_key"].tolist() == \
        [edited["run_key"]]
    assert collect.main([str(tmp_path / "single")]) == 0
    assert pd.read_parquet(tmp_path / "single" / "runs.parquet")["run_key"].tolist() == \
        [current["run_key"]]
    done = forked_cli("collect", str(tmp_path / "single"), "--fingerprint", "xyz", cwd=tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1
    assert "expected current, any or a code fingerprint" in done.stderr


# ---- copies and links are not the runs they are named after ---------------------------------


@pytest.mark.parametrize("how", ["copy", "symlink"])
def test_a_run_directory_under_another_runs_name_is_recomputed(tmp_path, capsys, how):
    specs = _specs(tmp_path, seeds=[0, 1, 2])
    assert sweep.run_specs(specs, n_jobs=1, progress=False) == []
    first, last = (store.run_dir(tmp_path, specs[i]) for i in (0, 2))
    shutil.rmtree(last)
    if how == "copy":
        shutil.copytree(first, last)
    else:
        last.symlink_to(first, target_is_directory=True)
    assert "is not this directory's" in store.verify(last)
    capsys.readouterr()
    assert sweep.run_specs(specs, n_jobs=1, progress=False) == []
    out, err = capsys.readouterr()
    assert "2 of 3 runs already done; 1 to run" in out
    warning = [line for line in err.splitlines() if line.startswith("warning:")]
    assert len(warning) == 1 and last.name in warning[0]
    runs, _ = store.collect(tmp_path / "single", write=False)
    assert sorted(runs["seed"]) == [0, 1, 2] and not last.is_symlink()
    assert store.is_done(first)                 # what the link pointed to is untouched


# ---- adapter libraries are in the run key ---------------------------------------------------


def _fake_distribution(root: Path, body: str) -> None:
    (root / "fakelib").mkdir(parents=True, exist_ok=True)
    (root / "fakelib" / "__init__.py").write_text(body)
    info = root / "fakelib-1.0.dist-info"
    info.mkdir(exist_ok=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fakelib\nVersion: 1.0\n")
    (info / "RECORD").write_text("fakelib/__init__.py,,\nfakelib-1.0.dist-info/METADATA,,\n"
                                 "fakelib-1.0.dist-info/RECORD,,\n")


def test_an_adapters_library_files_are_in_its_code_fingerprint(tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(tmp_path))
    _fake_distribution(tmp_path, "X = 1\n")
    identity.library_fingerprint.cache_clear()
    before = identity.library_fingerprint("fakelib")
    assert before.startswith("fakelib==1.0:")
    _fake_distribution(tmp_path, "X = 2\n")       # the library's source edited in place
    identity.library_fingerprint.cache_clear()
    assert identity.library_fingerprint("fakelib") not in (before, "fakelib==absent")
    identity.library_fingerprint.cache_clear()
    # an adapter wrapping it: its fingerprint follows the library's
    name = next(n for n in plugins.ADAPTERS if plugins.ADAPTERS[n][1] == "nevergrad")
    adapter = plugins.resolve(name)
    modules = ("uavbench.problems.benchmarks",)
    plain = identity.code_fingerprint(adapter, modules)
    monkeypatch.setitem(plugins.ADAPTERS, name, (plugins.ADAPTERS[name][0], "fakelib"))
    assert identity.code_fingerprint(adapter, modules) != plain
    pso = plugins.resolve("pso")
    assert identity.adapter_libraries(identity.algorithm_modules(pso)) == ()


# ---- narrowing a shipped experiment ---------------------------------------------------------


@pytest.mark.slow  # plans suite instances
def test_narrowing_keeps_the_overrides_of_the_algorithms_that_remain(tmp_path):
    notes: list[str] = []
    specs = _plan(tmp_path, "experiment=suite", "sweep.algorithms=[pso,tpcso]",
                  "sweep.problems=[g1-smooth-sparse-k10-0]", "sweep.seeds=[0]", notes=notes)
    assert {s["algorithm"] for s in specs} == {"pso", "tpcso"}
    assert {s["params"]["iterations"] for s in specs if s["algorithm"] == "tpcso"} == {80}
    assert len(notes) == 1 and notes[0].startswith("sweep.algorithm_overrides of acvdepso "
                                                   "dropped")
    with pytest.raises(ValueError, match="sweep.algorithm_overrides"):
        _plan(tmp_path, "experiment=suite", "sweep.algorithms=[spso]",
              "sweep.algorithm_overrides={nosuch: ['budget.iterations=3']}")


@pytest.mark.slow  # a suite dry run in a forked child
def test_a_narrowed_suite_dry_run_lists_its_grid_and_the_dropped_overrides(tmp_path):
    done = forked_cli("sweep", "experiment=suite", "sweep.algorithms=[spso,jso]",
                      "sweep.problems=[g1-smooth-sparse-k10-0,g1-rough-dense-k20-1]",
                      "dry_run=true", f"results_dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert "dropped" in lines[-2] and "tpcso, acvdepso" in lines[-2]
    assert lines[-1].endswith("dry run, nothing was run") and not (tmp_path / "suite").exists()


# ---- one line, exit 2 ------------------------------------------------------------------------


REFUSALS = [
    (["+sweep.nosuch=1"], r"sweep: unknown field\(s\) \['nosuch'\]"),
    (["experiment=sensitivity_sobol", "sensitivity.parameters={}"],
     "sensitivity.parameters: expected a mapping name -> {low, high, scale}, got {}"),
    (["dry_run=maybe"], "dry_run: expected true or false"),
    (["progress=sometimes"], "progress: expected true or false"),
    (["+force=2"], "force: expected true or false"),
    (["fused=maybe"], "config.fused: expected one of ['auto', 'always', 'never'], got 'maybe'"),
]


@pytest.mark.parametrize(("args", "message"), REFUSALS, ids=lambda a: str(a))
def test_sweep_refusals_are_one_line(tmp_path, args, message):
    import re

    done = forked_cli("sweep", "sweep.algorithms=[pso]", "sweep.problems=[sphere]", *args,
                      f"results_dir={tmp_path}", cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and (message in lines[0] or re.search(message, lines[0])), lines
    assert not list(tmp_path.iterdir())


def test_an_unwritable_results_dir_is_one_line(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    done = forked_cli("sweep", *TINY[:2], "sweep.algorithms=[pso]", "sweep.problems=[sphere]",
                      "budget.iterations=2", f"results_dir={blocker / 'results'}",
                      "progress=false", cwd=tmp_path)
    assert done.returncode == 2, (done.stdout, done.stderr)
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "results_dir: cannot write into" in lines[0]
    assert "Traceback" not in done.stderr


# ---- design.json: written by a sweep that runs, never by a dry run or a refusal --------------


SOBOL = ["experiment=sensitivity_sobol", "sweep.problems=[sphere]", "sweep.seeds=[0]",
         "budget.iterations=2", "algorithm.params.population_size=30",
         "sensitivity.samples=2", "sensitivity.parameters.elite_count.high=20", "n_jobs=1",
         "progress=false"]


@pytest.mark.slow  # two sensitivity plans in forked children
def test_a_dry_run_or_a_refused_sweep_leaves_design_json_as_it_was(tmp_path):
    design = tmp_path / "sensitivity_sobol" / "design.json"
    design.parent.mkdir(parents=True)
    design.write_text('{"finished": "experiment"}')
    for extra in (["sensitivity.samples=4", "dry_run=true"], ["n_jobs=0"]):
        done = forked_cli("sweep", *SOBOL, *extra, f"results_dir={tmp_path}", cwd=tmp_path)
        assert done.returncode in (0, 2), done.stderr
        assert design.read_text() == '{"finished": "experiment"}', extra


@pytest.mark.slow  # a sensitivity plan
def test_a_sweep_that_runs_writes_design_json_with_the_users_umask(tmp_path):
    previous = os.umask(0o022)
    store._umask.cache_clear()
    try:
        args = rewrite([*SOBOL, f"results_dir={tmp_path}"])
        with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
            cfg = compose("config", overrides=args)
            specs = sweep.plan(cfg, args)
            assert not (tmp_path / "sensitivity_sobol").exists()    # planning writes nothing
            sweep.write_design(cfg, specs, args)
    finally:
        os.umask(previous)
        store._umask.cache_clear()
    design = tmp_path / "sensitivity_sobol" / "design.json"
    record = json.loads(design.read_text())
    assert set(record["variants"]) == {s["variant"] for s in specs}
    assert design.stat().st_mode & 0o777 == 0o644


# ---- plug-ins are checked for reproducibility when planned -----------------------------------


def test_a_plugin_that_is_not_reproducible_refuses_the_sweep(tmp_path, monkeypatch):
    seen: list[str] = []

    def refuse(name: str) -> None:
        seen.append(name)
        raise ValueError(f"algorithm {name!r}: two runs under one key differ")

    monkeypatch.setattr(plugins, "check_reproducible", refuse)
    monkeypatch.setattr(sweep, "_CHECKED", set())
    _plan(tmp_path, "sweep.algorithms=[pso]", "sweep.problems=[sphere]", *TINY[2:])
    assert seen == []                                          # a built-in is not checked
    name = next(iter(plugins.ADAPTERS))
    with pytest.raises(ValueError, match="two runs under one key differ"):
        sweep.check_plugins(["pso", name])
    assert seen == [name]


# ---- planners and hanging runs end ---------------------------------------------------------


def _children(pid: int) -> list[int]:
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid and fields[0] != "Z":
            found.append(int(stat.parent.name))
    return found


def _alive(pids: list[int]) -> list[int]:
    alive = []
    for pid in pids:
        try:
            state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except OSError:
            continue
        if state != "Z":
            alive.append(pid)
    return alive


def _slow_row(index: int) -> list[dict]:
    time.sleep(120)
    return []


def _planning_child(ready: Path) -> None:
    sweep._ROWS[:] = [((), "default", [], f"a{i}", {}, [0]) for i in range(4)]
    sweep._plan_row = _slow_row  # the forked planners inherit it: each sleeps on its rows
    ready.write_text(str(os.getpid()))
    sweep._plan_rows(4, 2)


@pytest.mark.skipif(not sys.platform.startswith("linux") or not sweep.can_fork(),
                    reason="PR_SET_PDEATHSIG and fork are Linux's")
def test_killing_the_sweep_while_it_plans_ends_its_planners(tmp_path):
    child = multiprocessing.get_context("fork").Process(target=_planning_child,
                                                        args=(tmp_path / "ready",))
    child.start()
    deadline = time.time() + 60
    while time.time() < deadline and len(_children(child.pid)) < 2:
        time.sleep(0.05)
    planners = _children(child.pid)
    assert len(planners) >= 2, "the planners must have been forked"
    os.kill(child.pid, signal.SIGKILL)
    child.join()
    deadline = time.time() + 10
    while time.time() < deadline and _alive(planners):
        time.sleep(0.1)
    assert _alive(planners) == []


def _hangs_at_three(spec: dict) -> tuple[dict, bool]:
    if spec["x"] == 3:
        time.sleep(600)   # a call that never returns (a plug-in's ask in compiled code)
    return {"ok": True}, False


def _bounded_child(out: Path) -> None:
    sweep.execute = _hangs_at_three
    sweep.GRACE_S = 0.5
    specs = [{"x": i, "budget": {"seconds": 0.2}} for i in range(8)]
    started = time.perf_counter()
    results = list(sweep.bounded_results(specs, 2))
    out.write_text(json.dumps({"seconds": time.perf_counter() - started,
                               "results": [[s["x"], e] for s, e in results]}))


@pytest.mark.skipif(not sys.platform.startswith("linux") or not sweep.can_fork(),
                    reason="the bounded pool forks")
def test_a_hanging_run_is_ended_past_its_limit_and_the_others_go_on(tmp_path):
    out = tmp_path / "out.json"
    child = multiprocessing.get_context("fork").Process(target=_bounded_child, args=(out,))
    child.start()
    child.join(timeout=60)
    if child.is_alive():
        child.kill()
        pytest.fail("the sweep hung on a run past its budget.seconds")
    done = json.loads(out.read_text())
    errors = dict(done["results"])
    assert sorted(errors) == list(range(8)) and done["seconds"] < 30
    assert [x for x, e in errors.items() if e] == [3]
    assert "budget.seconds = 0.2" in errors[3] and "worker was ended" in errors[3]


def test_run_specs_bounds_runs_with_a_wall_limit_only(monkeypatch):
    chosen = []
    monkeypatch.setattr(sweep, "can_fork", lambda: True)
    monkeypatch.setattr(sweep, "bounded_results", lambda todo, n: chosen.append("bounded") or
                        [(s, None) for s in todo])
    monkeypatch.setattr(sweep, "_safe_execute", lambda s: chosen.append("serial") or (s, None))
    monkeypatch.setattr(store, "verify", lambda directory: "missing")
    monkeypatch.setattr(warmup, "cold_optimizers", lambda specs: [])
    monkeypatch.setattr(warmup, "warm_up", lambda specs: 0)
    spec = {"experiment": "x", "algorithm": "pso", "problem": {"name": "p"}, "seed": 0,
            "results_dir": "/nonexistent", "budget": {"iterations": 3}}
    sweep.run_specs([spec], n_jobs=1, progress=False)
    sweep.run_specs([{**spec, "budget": {"iterations": 3, "seconds": 5}}], n_jobs=1,
                    progress=False)
    assert chosen == (["serial", "bounded"] if sys.platform.startswith("linux") else
                      ["serial", "serial"])


# ---- the cold start says what it does -------------------------------------------------------


def test_a_cold_cache_is_the_sweeps_first_line_and_compiles_before_the_bar(tmp_path, capsys,
                                                                           monkeypatch):
    order: list[str] = []
    monkeypatch.setattr(warmup, "cold_optimizers", lambda specs: ["pso", "de"])
    monkeypatch.setattr(warmup, "warm_up", lambda specs: order.append("warm") or 1)
    monkeypatch.setattr(sweep, "execute", lambda spec: order.append("run") or ({}, False))
    specs = _specs(tmp_path, seeds=[0, 1])
    assert sweep.run_specs(specs, n_jobs=1, progress=False) == []
    first = capsys.readouterr().out.splitlines()[0]
    assert first == "compiling kernels for pso, de (once per install) ..."
    assert order == ["warm", "run", "run"]


def test_only_the_optimizers_that_will_run_a_kernel_are_named(tmp_path):
    sphere = _specs(tmp_path)                                   # no compiled code
    terrain = _specs(tmp_path, "problem=e1")
    de = _specs(tmp_path, "algorithm=de", "problem=e1")
    if not warmup.kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS=off: nothing is compiled")
    assert warmup.cold_optimizers(sphere, is_cold=lambda d: True) == []
    assert warmup.cold_optimizers(terrain + de, is_cold=lambda d: True) == ["pso", "de"]
    assert warmup.cold_optimizers(terrain + de, is_cold=lambda d: False) == []
    assert "uavbench.fused.terrain" in warmup.kernel_modules("de", "terrain")
    assert "uavbench.fused.terrain" not in warmup.kernel_modules("ga", "terrain")


def test_the_sweep_names_the_optimizers_it_runs_generically(tmp_path, monkeypatch, capsys):
    if not warmup.kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS=off: no fused loop runs")
    monkeypatch.setattr(warmup, "group_is_cold", lambda spec: True)  # nothing compiled yet
    monkeypatch.setattr(warmup, "warm_up", lambda specs: 0)
    specs = _specs(tmp_path, "algorithm=ga", "problem=e1", seeds=[0, 1])
    assert sweep.run_specs(specs, n_jobs=1, progress=False) == []
    lines = capsys.readouterr().out.splitlines()
    assert lines[:2] == ["compiling kernels for ga (once per install) ...",
                         "ga: the generic loop (2 runs would not repay compiling its fused "
                         "loop; fused=always compiles it)"]
    assert sweep.run_specs([{**s, "force": True} for s in specs], n_jobs=1, progress=False,
                           fused="always") == []
    assert "generic" not in capsys.readouterr().out


def test_the_generic_and_the_fused_loop_store_the_same_run(tmp_path, monkeypatch, capsys):
    # fused=never and fused=always: one run key, one config, one row; only the loop differs
    from uavbench.experiments import runner

    if not warmup.kernels_enabled():
        pytest.skip("UAVBENCH_KERNELS=off: no fused loop runs")
    taken = []
    loop = runner.fused_loop
    monkeypatch.setattr(runner, "fused_loop",
                        lambda *a: taken.append(a[0]) or loop(*a))
    rows = {}
    for mode in ("never", "always"):
        specs = _specs(tmp_path / mode, "algorithm=ga", "problem=e1", seeds=[0])
        assert sweep.run_specs(specs, n_jobs=1, progress=False, fused=mode) == []
        directory = store.run_dir(tmp_path / mode, specs[0])
        rows[mode] = (directory.name, store.read_summary(directory),
                      (directory / "config.yaml").read_text())
    assert taken == ["ga", "ga"]  # the warm-up's run and the run, fused=always only
    never, always = rows["never"], rows["always"]
    assert never[0] == always[0] and never[2] == always[2] and "fused" not in never[2]
    for field in ("best_f", "best_x", "evaluations", "iterations", "path"):
        assert never[1][field] == always[1][field], field


def test_the_warm_up_stores_nothing_and_leaves_one_thread(tmp_path):
    import threading

    specs = _specs(tmp_path, "problem=e1", seeds=[0, 1])
    threads = threading.active_count()
    assert warmup.warm_up(specs) == (1 if warmup.kernels_enabled() else 0)  # one group
    assert threading.active_count() == threads      # the sweep still forks its workers
    assert not (tmp_path / "single").exists()
