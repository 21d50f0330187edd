"""IOH export: a small sweep in the IOHprofiler format, read back by a parser and iohinspector."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from uavbench.experiments.export_ioh import HEADER, export


@pytest.fixture(scope="module")
def experiment(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("ioh")
    out = subprocess.run(
        [sys.executable, "-m", "uavbench", "sweep", "experiment=smoke",
         "sweep.algorithms=[pso, ga]", "sweep.problems=[sphere, rastrigin]",
         "sweep.seeds=[0, 1]",
         "budget.iterations=4", "n_jobs=1", "progress=false", f"results_dir={root}"],
        cwd=root, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    return root / "smoke"


def _blocks(path: Path) -> list[np.ndarray]:
    """Parse a .dat file: one (evaluations, raw_y) array per ``evaluations raw_y`` block."""
    blocks: list[list[tuple[int, float]]] = []
    for line in path.read_text().splitlines():
        if line == HEADER:
            blocks.append([])
        else:
            e, y = line.split()
            blocks[-1].append((int(e), float(y)))
    return [np.array(b, dtype=np.float64) for b in blocks]


def test_every_run_is_listed_with_its_best_and_its_improvements(experiment, tmp_path):
    runs = pd.read_parquet(experiment / "runs.parquet")
    written = export(experiment, tmp_path)
    assert len(written) == 4  # (pso, ga) x (sphere, rastrigin)
    listed = 0
    for meta_file in written:
        meta = json.loads(meta_file.read_text())
        assert meta["maximization"] is False and meta["attributes"] == ["evaluations", "raw_y"]
        cell = runs[(runs["algorithm"] == meta["algorithm"]["name"])
                    & (runs["problem"] == meta["function_name"])].sort_values("seed")
        (scenario,) = meta["scenarios"]
        assert scenario["dimension"] == 30
        entries = scenario["runs"]
        assert [r["evals"] for r in entries] == cell["evaluations"].tolist()
        assert [r["best"]["y"] for r in entries] == pytest.approx(cell["best_f"].tolist())
        blocks = _blocks(meta_file.parent / scenario["path"])
        assert len(blocks) == len(entries) == 2
        for block, entry in zip(blocks, entries, strict=True):
            assert block[0, 0] == 1 and np.isinf(block[0, 1])     # the split line
            assert np.all(np.diff(block[:, 0]) > 0)               # evaluations increase
            assert np.all(np.diff(block[1:, 1]) <= 0)             # best-so-far never rises
            assert block[-1, 0] == entry["evals"]
            assert block[-1, 1] == pytest.approx(entry["best"]["y"])
        listed += len(entries)
    assert listed == len(runs) == 8


def test_iohinspector_reads_the_export(experiment, tmp_path):
    iohinspector = pytest.importorskip("iohinspector")
    export(experiment, tmp_path)
    manager = iohinspector.DataManager()
    for folder in sorted(p for p in tmp_path.iterdir() if p.is_dir()):
        manager.add_folder(str(folder))
    overview = manager.overview.to_pandas()
    assert len(overview) == 8
    assert set(overview["algorithm_name"]) == {"pso", "ga"}
    runs = pd.read_parquet(experiment / "runs.parquet")
    assert sorted(overview["best_y"]) == pytest.approx(sorted(runs["best_f"]))
    data = manager.load(monotonic=True).to_pandas()
    assert data["run_id"].nunique() == 2 and data["data_id"].nunique() == 8


def test_the_cli_refuses_a_directory_without_runs(tmp_path):
    out = subprocess.run([sys.executable, "-m", "uavbench", "export-ioh", str(tmp_path),
                          "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert out.returncode == 2 and "neither runs.parquet nor runs/" in out.stderr
