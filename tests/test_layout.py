"""Layout tier: one namespace, rooms by concern, one home for checks, a wheel that works alone.

- every import of the suite's own code goes through ``uavbench.``;
- the generic protocol (``experiments/*.py``) imports neither the façade game nor flight;
  the analysis side (``paper_figures``) imports no runner, only the store's schema and files;
- validation helpers are defined once, in ``checks.py``;
- every package folder is listed in pyproject's ``packages``;
- the wheel holds only ``uavbench`` (default tier) and, installed alone into a fresh virtual
  environment, runs, sweeps and reports from an empty directory (slow tier).
"""

from __future__ import annotations

import ast
import os
import subprocess
import sys
import tomllib
import venv
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
OWN = ("algorithms", "problems", "experiments", "paper_figures", "configs", "checks", "paths",
       "cli", "testing", "jit")
SKIP = {".venv", ".ci-venv", "results", "outputs", "multirun", ".git", "build"}
CHECK_HELPERS = {"check_positive_int", "check_range", "check_bool", "check_choice",
                 "check_known_fields"}


def _sources() -> list[Path]:
    return [p for p in ROOT.rglob("*.py")
            if not SKIP & set(p.relative_to(ROOT).parts) and "plugin_pkg" not in p.parts]


def _imports(path: Path) -> list[str]:
    names = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names += [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
    return names


def test_every_own_import_goes_through_the_uavbench_namespace():
    bare = [(str(p.relative_to(ROOT)), name) for p in _sources() for name in _imports(p)
            if name.split(".")[0] in OWN]
    assert bare == []


def test_the_generic_protocol_imports_neither_the_facade_nor_flight():
    generic = sorted((ROOT / "experiments").glob("*.py"))
    assert len(generic) >= 8
    leaks = [(p.name, name) for p in generic for name in _imports(p)
             if name.startswith(("uavbench.experiments.facade", "uavbench.experiments.flight"))]
    assert leaks == []


def test_the_analysis_side_imports_no_runner():
    allowed = ("uavbench.experiments.schema", "uavbench.experiments.facade.files")
    leaks = [(str(p.relative_to(ROOT)), name) for p in (ROOT / "paper_figures").rglob("*.py")
             for name in _imports(p)
             if name.startswith("uavbench.experiments") and not name.startswith(allowed)]
    assert leaks == []


def test_validation_helpers_are_defined_once_in_checks():
    defined = [(str(p.relative_to(ROOT)), node.name) for p in _sources()
               for node in ast.walk(ast.parse(p.read_text(encoding="utf-8")))
               if isinstance(node, ast.FunctionDef) and node.name in CHECK_HELPERS]
    assert sorted({where for where, _ in defined}) == ["checks.py"]


def test_every_package_folder_is_listed_in_pyproject():
    listed = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]
                 ["packages"])
    folders = {"uavbench." + ".".join(p.parent.relative_to(ROOT).parts)
               for p in ROOT.rglob("__init__.py")
               if not SKIP & set(p.relative_to(ROOT).parts) and p.parent != ROOT
               and "tests" not in p.parts}
    assert folders <= listed, sorted(folders - listed)
    assert "uavbench" in listed


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("wheel")
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "-q",
                           "-w", str(out)], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    (path,) = out.glob("uavbench-*.whl")
    return path


def test_the_wheel_holds_only_uavbench_with_its_configs(wheel):
    names = zipfile.ZipFile(wheel).namelist()
    assert {n.split("/")[0] for n in names} == {"uavbench", wheel.name.split("-py3")[0]
                                                + ".dist-info"}
    assert "uavbench/configs/config.yaml" in names
    assert "uavbench/configs/problem/e1.yaml" in names
    assert "uavbench/configs/experiment/table2_embedded.yaml" in names
    assert not any(n.startswith("uavbench/tests/") for n in names)


@pytest.mark.slow
def test_the_wheel_alone_runs_sweeps_and_reports_from_an_empty_directory(wheel, tmp_path):
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    python = env_dir / "bin" / "python"
    install = subprocess.run([str(python), "-m", "pip", "install", "-q", str(wheel)],
                             capture_output=True, text=True, timeout=1200)
    assert install.returncode == 0, install.stderr[-2000:]
    work = tmp_path / "empty"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["PATH"] = f"{env_dir / 'bin'}{os.pathsep}{env['PATH']}"
    env["MPLBACKEND"] = "Agg"

    def cli(*args: str) -> subprocess.CompletedProcess:
        done = subprocess.run(list(args), cwd=work, env=env, capture_output=True, text=True,
                              timeout=900)
        assert done.returncode == 0, (args, done.stdout[-1500:], done.stderr[-1500:])
        return done

    cli("uavbench", "run", "problem=e1", "algorithm=fwlpso", "seed=0",
        "algorithm.params.population_size=40", "budget.iterations=3")
    cli("uavbench", "sweep", "experiment=table2_embedded", "sweep.seeds=[0]",
        "sweep.algorithms=[pso,fwlpso]", "sweep.problems=[e1,e2]",
        "algorithm.params.population_size=40", "budget.iterations=3", "progress=false")
    assert (work / "results" / "table2_embedded" / "runs.parquet").is_file()
    cli("uavbench", "report", "results/table2_embedded")
    assert (work / "results" / "report" / "index.html").is_file()
    bare = subprocess.run([str(python), "-c", "import algorithms"], cwd=work, env=env,
                          capture_output=True, text=True)
    assert bare.returncode != 0 and "No module named 'algorithms'" in bare.stderr
