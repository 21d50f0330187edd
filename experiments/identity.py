"""Run identity: the code and the data a run's numbers come from, as hashes.

A run's key (``store.run_key``) covers its resolved config and two more fields of its spec:

- ``code``: the sha256 of the source files that compute the numbers: the optimizer's own
  module(s) (the modules of its functions and Params, and what they import from their own
  package), the problem kind's package, and the runner and its seeding. Editing one
  optimizer reruns its runs and only those; an edited comment reruns too, which is fine.
- ``data``: the content sha256 of every data file the problem reads (the DEM), by name.
  Another map saved under a known name gets another key; putting a file back as it was finds
  the old runs again.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import importlib
import sys
from pathlib import Path

from uavbench.algorithms.base import Algorithm

RUNNER_MODULES = ("uavbench.experiments.runner", "uavbench.experiments.seeding")


def code_fingerprint(algorithm: Algorithm, problem_modules: tuple[str, ...]) -> str:
    """sha256 (16 hex digits) of the optimizer's, the problem's and the runner's sources."""
    modules = {getattr(obj, "__module__", None) for obj in
               (algorithm.init, algorithm.ask, algorithm.tell, algorithm.best, algorithm.Params)}
    files = set()
    for module in sorted(m for m in modules if m):
        files |= _module_closure(module)
    for module in (*problem_modules, *RUNNER_MODULES):
        files |= _package_files(module)
    return _hash_files(tuple(sorted(files)))


@functools.lru_cache(maxsize=256)
def _module_closure(module: str) -> frozenset[Path]:
    """The module's file and those it imports from its own top package (transitively)."""
    top = module.rsplit(".", 1)[0] if module.startswith("uavbench.") else module.split(".")[0]
    seen: set[str] = set()
    todo = [module]
    files: set[Path] = set()
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        seen.add(name)
        path = _source(name)
        if path is None:
            continue
        files.add(path)
        # (not the package itself: its __init__ is the registry of every optimizer)
        todo += [n for n in _imported(path) if n.startswith(top + ".")]
    return frozenset(files)


def _package_files(module: str) -> set[Path]:
    """Every .py file of ``module``'s package directory (or the module's file)."""
    path = _source(module)
    if path is None:
        return set()
    if path.name == "__init__.py":
        return set(path.parent.rglob("*.py"))
    return {path}


def _source(module: str) -> Path | None:
    loaded = sys.modules.get(module)
    if loaded is None:
        try:
            loaded = importlib.import_module(module)
        except ImportError:
            return None
    file = getattr(loaded, "__file__", None)
    return Path(file).resolve() if file else None


def _imported(path: Path) -> tuple[str, ...]:
    stat = path.stat()  # an edited file is parsed again
    return _imported_names(path, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=1024)
def _imported_names(path: Path, mtime_ns: int, size: int) -> tuple[str, ...]:
    """The modules (and ``module.name``s) a file imports absolutely, at any depth.

    Imports are statements: the walk skips expressions, most of a module's nodes (a sixth
    of the time of ``ast.walk``); each file is parsed once however many optimizers use it.
    """
    names: list[str] = []
    todo = [ast.parse(path.read_bytes())]
    while todo:
        node = todo.pop()
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names += [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names += [a.name for a in node.names]
        todo += [child for child in ast.iter_child_nodes(node) if not isinstance(child, ast.expr)]
    return tuple(names)


def _hash_files(files: tuple[Path, ...]) -> str:
    digest = hashlib.sha256()
    for path in files:
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def problem_modules(build: object) -> tuple[str, ...]:
    """The package a problem factory lives in (its whole package counts as its code)."""
    module = getattr(build, "__module__", "") or ""
    parts = module.split(".")
    if len(parts) > 3 and parts[:2] == ["uavbench", "problems"]:
        return (".".join(parts[:3]), "uavbench.problems.base")   # e.g. uavbench.problems.terrain
    return (module, "uavbench.problems.base")
