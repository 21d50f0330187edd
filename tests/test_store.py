"""The results store: atomic writes, resume after kill -9, launcher-independent numbers."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from uavbench.experiments import store

ROOT = Path(__file__).resolve().parents[1]
GRID = ["sweep.algorithms=[pso,fwlpso]", "sweep.problems=[sphere,rastrigin]"]


def _cli(module: str, *args: str, **kwargs) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", module, *args], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kwargs)


def _numbers(results: Path, experiment: str) -> dict:
    runs, curves = store.collect(results / experiment, write=False)
    assert runs["run_key"].is_unique
    return {(r.algorithm, r.problem, r.seed): (r.run_key, r.best_f, r.evaluations)
            for r in runs.itertuples()}


def test_a_failed_write_leaves_nothing_that_counts(tmp_path):
    spec = {"experiment": "x", "algorithm": "pso", "problem": {"name": "p"}, "seed": 0}
    target = store.run_dir(tmp_path, spec)

    def fill(directory):
        (directory / "curve.parquet").write_text("half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        store.write_run(target, spec, fill)
    assert not target.exists() and list(target.parent.iterdir()) == []


def _finished(runs: Path) -> int:
    """Run directories that count as done (``store.is_done``). Not every directory holding a
    summary.json: a run being written has one in its temporary directory (``.tmp-...``,
    which pathlib's glob matches) until it is renamed into place."""
    return sum(store.is_done(d) for d in runs.glob("*") if not d.name.startswith("."))


def test_kill_9_then_resume_equals_an_uninterrupted_sweep(tmp_path):
    args = [*GRID, "sweep.seeds={start:0,stop:6}", "experiment_name=resume", "n_jobs=1",
            "progress=false"]
    whole = _cli("uavbench.experiments.sweep", *args, f"results_dir={tmp_path / 'whole'}")
    runs = tmp_path / "cut" / "resume" / "runs"
    cut = _cli("uavbench.experiments.sweep", *args, f"results_dir={tmp_path / 'cut'}")
    deadline = time.time() + 300
    while time.time() < deadline and _finished(runs) < 5:
        time.sleep(0.05)
    os.kill(cut.pid, signal.SIGKILL)
    cut.wait()
    done_before = _finished(runs)
    assert 5 <= done_before < 24, "the sweep must be cut in the middle"
    resumed = _cli("uavbench.experiments.sweep", *args, f"results_dir={tmp_path / 'cut'}")
    out, err = resumed.communicate(timeout=300)
    assert resumed.returncode == 0, err
    assert f"{done_before} of 24 runs already done" in out
    assert whole.wait(timeout=300) == 0
    assert _numbers(tmp_path / "cut", "resume") == _numbers(tmp_path / "whole", "resume")


def test_hydra_joblib_launcher_equals_the_serial_sweep(tmp_path):
    # two variants: a multirun cell runs every variant, and the multirun ends collected
    common = ["sweep.seeds=[0,1]", "experiment_name=launch", "budget.iterations=20",
              "sweep.variants={default: [], small: ['algorithm.params.population_size=30']}"]
    multirun = _cli("uavbench.experiments.run", "-m", "hydra/launcher=joblib",
                    "hydra.launcher.n_jobs=2", "algorithm=pso,fwlpso",
                    "problem=sphere,rastrigin", *common, f"results_dir={tmp_path / 'hydra'}")
    serial = _cli("uavbench.experiments.sweep", *GRID, *common, "n_jobs=1", "progress=false",
                  f"results_dir={tmp_path / 'serial'}")
    outs = []
    for process in (multirun, serial):
        out, err = process.communicate(timeout=300)
        assert process.returncode == 0, err
        outs.append(out)
    assert "[pso/sphere/small] pso on sphere seed 1" in outs[0]   # each line names its cell
    tables = []
    for where in ("hydra", "serial"):
        runs = pd.read_parquet(tmp_path / where / "launch" / "runs.parquet")
        tables.append(runs[["algorithm", "problem", "variant", "seed", "run_key", "best_f",
                            "evaluations"]].sort_values("run_key").reset_index(drop=True))
    assert len(tables[0]) == 16 and set(tables[0]["variant"]) == {"default", "small"}
    pd.testing.assert_frame_equal(tables[0], tables[1])


def test_a_runs_curve_file_reads_back_as_its_curve(tmp_path):
    # curve.parquet is written from the run's arrays (no DataFrame); it must read back as
    # the DataFrame RunResult.curve gives, and gather with a curve pandas wrote
    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from uavbench.algorithms import ALGORITHMS
    from uavbench.experiments.runner import Budget, run
    from uavbench.problems import build_problem

    problem = build_problem({"kind": "sphere", "dim": 5})
    pso = ALGORITHMS["pso"]
    result = run(pso, pso.Params(population_size=10), problem, Budget(iterations=4),
                 np.random.default_rng(0))
    store.write_curve(tmp_path / "curve.parquet", result.trace)
    back = pq.read_table(tmp_path / "curve.parquet").to_pandas()
    assert list(back.columns) == ["iteration", "evaluations", "best"] and len(back) == 5
    pd.testing.assert_frame_equal(back, result.curve)
    result.curve.to_parquet(tmp_path / "pandas.parquet", index=False)
    both = pa.concat_tables([pq.read_table(tmp_path / name) for name in
                             ("pandas.parquet", "curve.parquet")],
                            promote_options="default").to_pandas()
    pd.testing.assert_frame_equal(both, pd.concat([result.curve] * 2, ignore_index=True))
