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

ROOT = Path(__file__).resolve().parents[2]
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


@pytest.mark.slow  # over 8 s warm: a whole sweep or report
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


@pytest.mark.slow  # a joblib-launched multirun and a serial sweep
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


def _cell_specs(tmp_path: Path, algorithm: str, seeds: list[int]) -> list[dict]:
    from hydra import compose, initialize_config_dir

    from uavbench.experiments.specs import make_specs
    from uavbench.paths import configs_dir

    with initialize_config_dir(config_dir=str(configs_dir()), version_base="1.3"):
        cfg = compose("config", overrides=[
            f"algorithm={algorithm}", "problem=e1", "budget.iterations=4",
            "algorithm.params.population_size=30", f"results_dir={tmp_path}"])
    return make_specs(cfg, seeds)


@pytest.mark.parametrize("algorithm", ["pso", "spso"])  # spso: the compiled particle loop
def test_a_cells_runs_share_one_problem_and_keep_their_numbers(tmp_path, algorithm):
    """A worker builds a cell's problem once (``specs.cell_problem``): each seed's numbers
    are those of a run on a problem built for it alone, in any order."""
    from uavbench.algorithms import get_algorithm
    from uavbench.experiments.runner import Budget, run
    from uavbench.experiments.seeding import run_rng
    from uavbench.experiments.specs import cell_problem, execute
    from uavbench.problems import build_problem

    specs = _cell_specs(tmp_path, algorithm, [2, 0, 1])
    assert cell_problem(specs[0]) is cell_problem(specs[2])
    rows = [execute(spec)[0] for spec in specs]
    optimizer = get_algorithm(algorithm)
    for spec, row in zip(specs, rows, strict=True):
        alone = build_problem(spec["problem"], spec["encoding"])
        result = run(optimizer, optimizer.Params(**spec["params"]), alone,
                     Budget(**spec["budget"]), run_rng(spec["seed"], algorithm, alone.name),
                     spec["max_redraws"])
        assert (row["seed"], row["best_f"], row["evaluations"]) == \
            (spec["seed"], result.best_f, result.evaluations)


def test_config_yaml_is_the_dump_of_the_spec(tmp_path):
    """``config.yaml`` is dumped once per cell and its seed line filled in: the same text
    as dumping each spec."""
    import yaml

    specs = _cell_specs(tmp_path, "fwlpso", [0, 7, 12, 49])
    for spec in specs + [{**specs[0], "seed": 3, "variant": "other"}]:
        assert store.config_text(spec) == yaml.dump(spec, Dumper=store.SAFE_DUMPER,
                                                    sort_keys=True)
    assert "\nseed: 12\n" in store.config_text(specs[2])


def test_a_worker_runs_and_stores_without_importing_pandas(tmp_path):
    """A pool worker imports the sweep's module and executes specs: pandas (0.3-0.5 s to
    import) is left to collecting, in the sweep's own process."""
    code = (
        "import sys\n"
        "from hydra import compose, initialize_config_dir\n"
        "from uavbench.experiments import sweep\n"
        "from uavbench.experiments.specs import make_specs\n"
        "from uavbench.paths import configs_dir\n"
        "with initialize_config_dir(config_dir=str(configs_dir()), version_base='1.3'):\n"
        "    cfg = compose('config', overrides=['algorithm=pso', 'problem=sphere',\n"
        "        'budget.iterations=3', 'algorithm.params.population_size=10',\n"
        f"        'results_dir={tmp_path}'])\n"
        "spec, error = sweep._safe_execute(make_specs(cfg, [0])[0])\n"
        "print(error, 'pandas' in sys.modules)\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split() == ["None", "False"]
    assert len(list((tmp_path / "single" / "runs").glob("pso__sphere__*"))) == 1


def test_curve_columns_become_the_arrays_pyarrow_makes():
    import numpy as np
    import pyarrow as pa

    values = np.arange(12, dtype=np.int64) * 7 - 30
    for column in (values, values.astype(np.float64) / 3, values.astype(np.int32),
                   values.astype(np.float32), values.astype(np.uint16)[::3], values > 0,
                   np.array([np.inf, -0.0, np.nan, 5e-324])):
        got, want = store._arrow(column), pa.array(column)
        assert got.type == want.type and len(got) == len(want) == len(column)
        np.testing.assert_array_equal(got.to_numpy(zero_copy_only=False), column)


@pytest.mark.slow  # a whole smoke sweep in its own process
def test_a_sweep_states_its_phases_for_the_bench(tmp_path):
    """The sweep's last line gives its planning, pool and collecting times; the bench's
    protocol reads them (``bench.protocol.sweep_phases``)."""
    from uavbench.experiments.bench.protocol import sweep_phases

    done = _cli("uavbench.experiments.sweep", "experiment=smoke", f"results_dir={tmp_path}",
                "progress=false", "n_jobs=1")
    out, err = done.communicate(timeout=600)
    assert done.returncode == 0, err
    last = out.strip().splitlines()[-1]
    phases = sweep_phases(last)
    assert phases is not None and all(t >= 0 for t in phases), last
    assert "memory of this process" in last and sweep_phases("no phases here") is None


@pytest.mark.parametrize("rows", [1, 151, 20_001])
def test_the_curve_file_is_plain_parquet_that_any_reader_reads(tmp_path, rows):
    """``curvefile`` writes curve.parquet without pyarrow: pyarrow and pandas read it as the
    table built from the arrays, and ``curvefile.read`` reads it back (another writer's
    file, a truncated or edited one: None, and pyarrow reads the others)."""
    import io

    import numpy as np
    import pyarrow as pa
    import pyarrow.parquet as pq

    from uavbench.experiments import curvefile

    columns = {"iteration": np.arange(rows, dtype=np.int64),
               "evaluations": np.arange(rows, dtype=np.int64) * 30,
               "best": np.r_[np.inf, np.linspace(9.0, 1.0, rows - 1)],
               "uav": np.arange(rows, dtype=np.int32), "f": np.ones(rows, np.float32)}
    store.write_curve(tmp_path / "curve.parquet", columns)
    content = (tmp_path / "curve.parquet").read_bytes()
    built = pa.Table.from_arrays([pa.array(v) for v in columns.values()], names=list(columns))
    assert pq.read_table(tmp_path / "curve.parquet").equals(built)
    pd.testing.assert_frame_equal(pd.read_parquet(io.BytesIO(content)), built.to_pandas())
    back = curvefile.read(content)
    assert list(back) == list(columns)
    for name, values in columns.items():
        assert back[name].dtype == values.dtype and np.array_equal(back[name], values)
    buffer = pa.BufferOutputStream()
    pq.write_table(built, buffer, compression="NONE", use_dictionary=False)
    assert curvefile.read(buffer.getvalue().to_pybytes()) is None      # pyarrow's: not ours
    for broken in (content[:-1], content[:50] + content[51:], b"", b"PAR1PAR1"):
        assert curvefile.read(broken) is None
    run = tmp_path / "x__y__default__seed0__k"
    run.mkdir()
    (run / "curve.parquet").write_bytes(buffer.getvalue().to_pybytes())
    assert store._read_curve(run, {"run_key": "k"}).equals(built)      # pyarrow reads it
    assert store._read_curve(run, {"run_key": "k"}, content).equals(built)
