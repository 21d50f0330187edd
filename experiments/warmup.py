"""A sweep's compiled kernels, made ready before its runs start.

The first run of an optimizer on a fresh install compiles its kernels (numba's on-disk
cache holds them afterwards): the terrain cost, the fused loops (``uavbench.fused``), an
optimizer's own compiled steps. Done inside the pool, the compile stalls the progress bar
on a run and its ETA counts the compile as if every run took that long.

So the sweep, before its pool starts:

- chooses, with ``fused=auto``, which fused loops to run (``plan_fused``): one the cache
  holds, or one whose runs save more time than its compile costs (a loop adds some 7.5 s
  to the warm-up on a 2-core VM; 80 table2_embedded runs of GA save about 3 s by it,
  6,000 suite runs of DE minutes); the others' runs take the generic loop, the same
  numbers, and one line names them;
- says so when the cache is cold (``cold_optimizers``: no stamp of a completed warm-up
  of that group for these kernel sources, numba and Python, beside numba's cache), on
  its first line: ``compiling kernels for pso, de (once per install) ...``;
- compiles (or loads from the cache) in its own process what the runs still to do use
  (``warm_up``): one short run per (optimizer, problem kind, encoding, parameter types) of
  those runs, a built-in optimizer's one iteration on the cell's own problem, or for a
  plug-in optimizer only its problem's cost, then the terms of one row (what a stored run
  asks of its best). Instances of a kind that differ only by their data (their map, their
  name) are one group: they run the same compiled code. Forked workers inherit what was
  compiled and the problems built; other workers load the cache the warm-up wrote. The
  bar starts after it, so its ETA is the runs' alone.

The warm-up compiles in one process, not split over the workers: numba's on-disk cache is
not safe for two processes compiling the same function at once (its index file is read,
extended and written back unlocked, so two new signatures saved together can leave the
index pointing one signature at the other's machine code; numba issue 4807 is open), and
the groups of a sweep share most of their kernels (the problem's cost above all).

Nothing the warm-up computes is stored, and it draws from its own generator: no run's
numbers change. A warm-up that fails is left to the run itself to report.
"""

from __future__ import annotations

import functools
import hashlib
import importlib
import json
import sys
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path

import numpy as np

from uavbench.experiments.identity import problem_modules

KERNEL_MARKS = ("@njit", "@jit", "numba.njit", "numba.jit")  # a source that compiles


def kernels_enabled() -> bool:
    from uavbench.numerics import kernels_enabled as enabled

    return enabled()


def kernel_modules(algorithm: str, kind: str, fused: bool = True) -> tuple[str, ...]:
    """The modules whose compiled functions a run of ``algorithm`` on a problem of ``kind``
    may call: the fused loop's (and the compiled-draws probe it checks first; not with
    ``fused=False``, the generic loop), the problem kind's package's, and the optimizer's
    own (each only if its source compiles)."""
    if not kernels_enabled():
        return ()
    from uavbench.fused import FUSED

    found: list[str] = []
    entry = FUSED.get((algorithm, kind)) if fused else None
    if entry is not None:
        found += [entry.partition(":")[0] if isinstance(entry, str) else entry.__module__,
                  "uavbench.numerics.probe"]
    try:
        from uavbench.algorithms import get_algorithm
        from uavbench.problems import get_problem_kind

        package = problem_modules(get_problem_kind(kind).build)[0]
        found += _compiling_modules(package)
        found += [m for m in _algorithm_modules(get_algorithm(algorithm))
                  if _compiles(_source(m))]
    except (ValueError, ImportError):  # refused when the run is planned, not here
        pass
    return tuple(dict.fromkeys(found))


def _algorithm_modules(algorithm: object) -> list[str]:
    from uavbench.experiments.identity import algorithm_modules

    return sorted(algorithm_modules(algorithm))


@functools.lru_cache(maxsize=64)
def _compiling_modules(package: str) -> tuple[str, ...]:
    """The modules of ``package`` (or the module itself) whose source compiles a kernel."""
    path = _source(package)
    if path is None:
        return ()
    if path.name != "__init__.py":
        return (package,) if _compiles(path) else ()
    names = []
    for file in sorted(path.parent.rglob("*.py")):
        relative = file.relative_to(path.parent).with_suffix("")
        parts = [p for p in relative.parts if p != "__init__"]
        if _compiles(file):
            names.append(".".join([package, *parts]))
    return tuple(names)


def _source(module: str) -> Path | None:
    try:
        spec = importlib.util.find_spec(module)
    except (ImportError, ValueError):
        return None
    origin = getattr(spec, "origin", None)
    return Path(origin) if origin and origin.endswith(".py") else None


def _compiles(path: Path | None) -> bool:
    if path is None:
        return False
    try:
        text = path.read_text(errors="ignore")
    except OSError:
        return False
    return any(mark in text for mark in KERNEL_MARKS)


def dispatchers(module: str) -> list[object]:
    """The numba functions ``module`` defines (imported here)."""
    try:
        loaded = importlib.import_module(module)
    except ImportError:
        return []
    return [value for value in vars(loaded).values()
            if hasattr(value, "py_func") and hasattr(value, "stats")
            and getattr(value.py_func, "__module__", None) == module]


def group_is_cold(spec: dict) -> bool:
    """Whether the runs of ``spec``'s group (``_groups``) would compile a kernel here: a
    kernel of theirs has numba's cache off, or the warm-up has not completed for this group,
    these kernel sources, this numba and this Python in the cache directories in use (its
    stamp files, beside numba's cache: wiping the cache wipes them)."""
    stamps = _stamps(spec)
    return stamps is not None and not all(path.exists() for path in stamps)


def _stamps(spec: dict) -> list[Path] | None:
    """The stamp files of ``spec``'s group, one per cache directory of its kernels; [] if a
    kernel caches nothing (it compiles in every process), None if it runs no kernel."""
    modules = kernel_modules(spec["algorithm"], _kind(spec), spec.get("fused", True))
    found = [d for module in modules for d in dispatchers(module)]
    if not found:
        return None
    directories = set()
    for dispatcher in found:
        try:
            directories.add(Path(dispatcher.stats.cache_path))
        except (AttributeError, TypeError):  # no cache: compiled in every process
            return [Path("/nonexistent/uavbench-uncached")]
    digest = hashlib.sha256(_group_key(spec).encode())
    for module in modules:
        digest.update(_source_digest(_source(module)).encode())
    digest.update(f"{_numba_version()} {sys.version}".encode())
    name = f"uavbench-warm-{digest.hexdigest()[:16]}.stamp"
    return [directory / name for directory in sorted(directories)]


def _source_digest(path: Path | None) -> str:
    if path is None:
        return ""
    stat = path.stat()
    return _digest_of(path, stat.st_mtime_ns, stat.st_size)


@functools.lru_cache(maxsize=128)
def _digest_of(path: Path, mtime_ns: int, size: int) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _numba_version() -> str:
    try:
        from importlib.metadata import version

        return version("numba")
    except Exception:  # noqa: BLE001 - any failure: no version to key on
        return ""


def cold_optimizers(specs: Iterable[dict],
                    is_cold: Callable[[dict], bool] | None = None) -> list[str]:
    """The optimizers of ``specs``, in order, whose runs would compile a kernel now
    (``is_cold``: of a group's spec, default ``group_is_cold``)."""
    is_cold = is_cold or group_is_cold
    cold = [spec["algorithm"] for spec in _groups(list(specs))
            if kernel_modules(spec["algorithm"], _kind(spec), spec.get("fused", True))
            and is_cold(spec)]
    return list(dict.fromkeys(cold))


def message(optimizers: Sequence[str]) -> str:
    """The sweep's first line when its kernels are compiled."""
    return f"compiling kernels for {', '.join(optimizers)} (once per install) ..."


FUSE_MODES = ("auto", "always", "never")  # the sweep option ``fused``
DEFAULT_POPULATION = 100  # rows a generation where an optimizer's Params name no size


def plan_fused(specs: Sequence[dict], workers: int,
               mode: str = "auto") -> tuple[list[dict], list[str]]:
    """``specs``, each run that takes the generic loop marked ``fused: False``; and the
    optimizers so marked. Both loops give the same numbers (``uavbench.fused``): this
    chooses the time only. ``always``: every run through its fused loop; ``never``: none.
    ``auto``: a fused loop whose compiled code the cache holds for every group of its runs,
    or whose runs save more than compiling it costs, once the saving is shared among
    ``workers`` (``fused_saving`` against ``fused.COMPILE_S``; an optimizer whose overhead
    is unknown: compiled). Optimizers that share one loop (PSO and SPSO) share its saving."""
    from uavbench.fused import COMPILE_S, FUSED

    if mode not in FUSE_MODES:
        raise ValueError(f"fused: expected one of {', '.join(FUSE_MODES)}, got {mode!r}")
    loops: dict[object, list[dict]] = {}
    for spec in specs:
        entry = FUSED.get((spec["algorithm"], _kind(spec)))
        if entry is not None and kernels_enabled():
            loops.setdefault(entry if isinstance(entry, str) else id(entry), []).append(spec)
    generic: set[int] = set()
    for runs in loops.values():
        if mode == "always":
            continue
        warm = not any(group_is_cold(spec) for spec in _groups(runs))
        if mode == "never" or not (warm or fused_saving(runs) / max(1, workers) >= COMPILE_S):
            generic.update(id(spec) for spec in runs)
    planned = [{**spec, "fused": False} if id(spec) in generic else spec for spec in specs]
    names = [spec["algorithm"] for spec in specs if id(spec) in generic]
    return planned, list(dict.fromkeys(names))


def fused_saving(specs: Iterable[dict]) -> float:
    """Seconds the runs of ``specs`` would spend in their generic loops beyond their fused
    ones (``fused.GENERIC_OVERHEAD`` by the generations and rows each budget gives; inf
    where an overhead or a budget in counts is unknown)."""
    from uavbench.fused import GENERIC_OVERHEAD

    total = 0.0
    for spec in specs:
        overhead = GENERIC_OVERHEAD.get(spec["algorithm"])
        size = run_size(spec)
        if overhead is None or size is None:
            return float("inf")
        total += size[0] * overhead[0] + size[1] * overhead[1]
    return total


def run_size(spec: dict) -> tuple[float, float] | None:
    """(generations, rows) a run of ``spec`` prices, estimated from its budget and its
    population size; None for a run bounded by its wall time alone."""
    budget = spec.get("budget") or {}
    iterations, evaluations = budget.get("iterations"), budget.get("evaluations")
    population = float(_population(spec))
    sizes = [(float(n), n * population) for n in [iterations] if n is not None]
    sizes += [(n / population, float(n)) for n in [evaluations] if n is not None]
    return min(sizes) if sizes else None


def _population(spec: dict) -> int:
    size = (spec.get("params") or {}).get("population_size")
    size = _default_population(str(spec["algorithm"])) if size is None else size
    return int(size) if isinstance(size, int | np.integer) and size > 0 else DEFAULT_POPULATION


@functools.lru_cache(maxsize=64)
def _default_population(algorithm: str) -> object:
    """The population size an optimizer's Params default to (None if they name none)."""
    try:
        from uavbench.algorithms import get_algorithm

        return getattr(get_algorithm(algorithm).Params(), "population_size", None)
    except (ValueError, ImportError, TypeError):
        return None


def generic_message(optimizers: Sequence[str], runs: int) -> str:
    """The line that says which optimizers a sweep runs through their generic loops."""
    loops = "its fused loop" if len(optimizers) == 1 else "their fused loops"
    return (f"{', '.join(optimizers)}: the generic loop ({runs} run{'s' * (runs != 1)} would"
            f" not repay compiling"
            f" {loops}; fused=always compiles {'it' if len(optimizers) == 1 else 'them'})")


def warm_up(specs: Sequence[dict]) -> int:
    """Compile (or load) the kernels ``specs`` use, in this process, and stamp each group
    warmed beside numba's cache; the groups warmed."""
    from uavbench.algorithms.plugins import builtins

    warmed = 0
    for spec in _groups(specs):
        if not kernel_modules(spec["algorithm"], _kind(spec), spec.get("fused", True)):
            continue
        try:
            _warm(spec, spec["algorithm"] in builtins())
        except Exception:  # noqa: BLE001 - the run itself reports what fails
            continue
        warmed += 1
        for stamp in _stamps(spec) or ():
            try:
                stamp.touch()
            except OSError:  # a cache directory this process cannot write: no stamp
                pass
    return warmed


def _groups(specs: Sequence[dict]) -> list[dict]:
    """One spec per (optimizer, problem kind and switches, encoding, parameter types and
    switches, evaluation budget or not): what selects the compiled functions and their
    types, not the numbers (the instance, the seed, a float parameter's value)."""
    from uavbench.problems import get_problem_kind

    found: dict[str, dict] = {}
    for spec in specs:
        try:
            if get_problem_kind(spec["problem"].get("kind")).runner:
                continue  # a kind with its own run (the façade game): not the runner's loop
        except ValueError:
            continue
        found.setdefault(_group_key(spec), spec)
    return list(found.values())


def _group_key(spec: dict) -> str:
    return json.dumps([spec["algorithm"], _switches(spec["problem"], SKIPPED),
                       spec.get("encoding"), _switches(spec.get("params") or {}),
                       (spec.get("budget") or {}).get("evaluations") is None,
                       spec.get("fused", True)],
                      sort_keys=True, default=str)


# problem fields that name an instance, not a code path (the terrain kernels take every DEM
# as one type: ``problems.terrain.kernel.dem_pair``)
SKIPPED = ("name", "dem", "data_dir", "suite")


def _switches(fields: dict, skipped: Sequence[str] = ()) -> dict:
    """Each field's type, and its value where it may choose a code path (bool, str, None)."""
    return {k: (type(v).__name__, v if isinstance(v, bool | str) or v is None else 0)
            for k, v in sorted(fields.items()) if k not in skipped}


def _warm(spec: dict, builtin: bool) -> None:
    """One iteration of a built-in optimizer on the spec's problem; a plug-in's problem's
    cost only (a plug-in's own code is run by its runs, and checked by ``check_reproducible``).
    Then the terms of one row, as a stored run asks them of its best (``specs``): compiled
    here once, not in each worker at the end of its first run."""
    from uavbench.algorithms import get_algorithm
    from uavbench.experiments.runner import Budget, run
    from uavbench.experiments.specs import cell_problem

    problem = cell_problem(spec)
    rng = np.random.default_rng(0)
    if not builtin:
        lower, upper = (np.asarray(b, dtype=np.float64) for b in problem.bounds)
        X = rng.uniform(lower, upper, size=(2, lower.size))
        problem.evaluate(X)
        best = X[0]
    else:
        algorithm = get_algorithm(spec["algorithm"])
        evaluations = (spec.get("budget") or {}).get("evaluations")
        best = run(algorithm, algorithm.Params(**spec["params"]), problem,
                   Budget(iterations=1, evaluations=evaluations), rng, 0,
                   spec.get("fused", True)).best_x
    problem.terms(np.asarray(best, dtype=np.float64)[None, :])


def _kind(spec: dict) -> str:
    return str(spec["problem"].get("kind") or "")


def say(line: str) -> None:
    print(line, file=sys.stdout, flush=True)
