"""Run specs: the plain, resolved description of one run, and how one is executed.

A spec is a dict (picklable, so any worker can take it) with the fields ``experiment``,
``variant``, ``algorithm``, ``params`` (the resolved Params), ``encoding``, ``problem``
(the problem's config fields), ``seed``, ``budget``, optionally ``game`` (façade) and
``results_dir``. The same spec gives the same numbers in any process: its generator is
``run_rng(seed, algorithm, problem name)``.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import json
import resource
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
from omegaconf import DictConfig, OmegaConf

from uavbench.algorithms import build_params, get_algorithm
from uavbench.algorithms.plugins import source as algorithm_source
from uavbench.checks import check_bool, check_memory, check_name, check_positive_int
from uavbench.experiments import store
from uavbench.experiments.grid import expand_seeds
from uavbench.experiments.identity import code_fingerprint, problem_modules
from uavbench.experiments.runner import Budget, check_best, run
from uavbench.experiments.seeding import run_rng
from uavbench.problems import ProblemKind, build_problem, get_problem_kind
from uavbench.problems import source as problem_source
from uavbench.problems.base import Problem
from uavbench.problems.terrain.dem import data_sha256
from uavbench.problems.terrain.encoding import code_modules as encoding_modules


def make_specs(cfg: DictConfig, seeds: list[int] | None = None) -> list[dict]:
    """The specs of one (algorithm, problem, variant) cell for ``seeds`` (default: cfg's)."""
    container = OmegaConf.to_container(cfg, resolve=True)
    algorithm = container["algorithm"]
    name = algorithm["name"]
    params = dataclasses.asdict(build_params(name, algorithm.get("params") or {}))
    # a wall limit left null is no part of a run's identity (its key stays that of a run
    # stored before the field existed); a set one is
    budget = {k: v for k, v in dict(container["budget"]).items()
              if not (k == "seconds" and v is None)}
    Budget(**budget)  # refuse a bad budget before any run starts
    redraws = container.get("initialisation", {}).get("max_redraws", 0)
    check_positive_int("initialisation", "max_redraws", redraws, 0)
    if seeds is None:
        seeds = container.get("seeds") or [container["seed"]]
    seeds = expand_seeds(seeds, "seeds")
    experiment = container.get("experiment_name", "single")
    variant = container.get("variant") or "default"
    check_name("config", "experiment_name", experiment)
    check_name("config", "variant", variant)
    check_name("algorithm", "name", name, import_path=True)
    check_name("problem", "name", container["problem"].get("name"))
    kind = get_problem_kind(container["problem"].get("kind"))
    # the problem is built once per cell: a bad scenario or DEM is refused before any run
    problem = build_problem(container["problem"], algorithm.get("encoding"))
    code, data = current_identity(name, container["problem"], algorithm.get("encoding"))
    population = params.get("population_size") or 1000  # None: sized from dim by the algorithm
    check_memory(f"algorithm {name}", population, problem.dim,
                 _iterations_bound(budget, population))
    base = {
        "experiment": experiment,
        "variant": variant,
        "algorithm": name,
        "params": params,
        "encoding": algorithm.get("encoding"),
        "problem": container["problem"],
        "budget": budget,
        "max_redraws": redraws,
        "results_dir": str(container.get("results_dir", "results")),
        "force": _check_force(container.get("force", False)),
        # run identity: the code and the data the numbers come from (experiments.identity)
        "code": code,
        "data": data,
    }
    for section in kind.sections:
        base[section] = container.get(section) or {}
    return [{**base, "seed": int(seed)} for seed in seeds]


def current_identity(algorithm: str, problem: dict,
                     encoding: str | None = None) -> tuple[str, dict[str, str]]:
    """A run's identity with the code and data installed now: the code fingerprint of
    ``algorithm`` on a problem of ``problem``'s kind, and the sha256 of each data file the
    problem config reads, by file name (the ``code`` and ``data`` fields of its spec)."""
    return current_code(algorithm, problem, encoding), current_data(problem)


def current_code(algorithm: str, problem: dict, encoding: str | None = None) -> str:
    """The code fingerprint of ``algorithm`` on a problem of ``problem``'s kind, now; a
    plug-in encoding's module (``algorithm.encoding=module:ATTR``) is part of it."""
    kind = get_problem_kind(problem.get("kind"))
    return code_fingerprint(get_algorithm(algorithm),
                            _code_modules(kind) + encoding_modules(encoding))


def current_data(problem: dict) -> dict[str, str]:
    """The sha256 of each data file ``problem`` reads, by file name, now."""
    kind = get_problem_kind(problem.get("kind"))
    return {path.name: data_sha256(path) for path in kind.data_files(problem)}


def _code_modules(kind: ProblemKind) -> tuple[str, ...]:
    modules = problem_modules(kind.build)
    if kind.runner:  # a kind with its own run (the façade game): its package is its code too
        modules += (kind.runner.partition(":")[0].rsplit(".", 1)[0],)
    return modules


def _iterations_bound(budget: dict, population: int) -> int:
    if budget.get("iterations"):
        return int(budget["iterations"])
    if budget.get("evaluations"):
        return int(budget["evaluations"]) // max(int(population), 1) + 1
    return 1  # a wall-time limit only: the memory of one population


def _check_force(value: object) -> bool:
    check_bool("config", "force", value)
    return bool(value)


def resolve(target: str) -> Callable:
    """``"package.module:attribute"`` -> the attribute (imported on first use)."""
    module, _, attribute = target.partition(":")
    return getattr(importlib.import_module(module), attribute)


@functools.cache
def _threadpools() -> Any:
    from threadpoolctl import ThreadpoolController  # the BLAS libraries loaded by now

    return ThreadpoolController()


@contextmanager
def one_blas_thread() -> Iterator[None]:
    """BLAS on one thread while a run lasts, as it was before afterwards.

    The suite's parallelism is across runs (a sweep's workers, a multirun's jobs); an
    optimizer's linear algebra is on small matrices (CMA-ES's eigendecomposition of a
    D x D covariance), where more BLAS threads only contend with the other workers for the
    cores. threadpoolctl's documented controller, made once per process."""
    with _threadpools().limit(limits=1, user_api="blas"):
        yield


def execute(spec: dict) -> tuple[dict | None, bool]:
    """Run ``spec`` unless its directory is done; returns (summary row, was it cached).

    ``force`` recomputes a finished run. A run another live process has claimed (two sweeps
    on one store) is left to it: the row is then None.
    """
    key = store.run_key(spec)
    directory = store.run_dir(Path(spec["results_dir"]), spec, key)
    force = bool(spec.get("force", False))
    if not force and store.is_done(directory):
        return store.read_summary(directory), True
    if not store.claim(directory):
        return None, False
    try:
        if not force and store.is_done(directory):  # finished while we were claiming
            return store.read_summary(directory), True
        # where the store is and whether the fused loop runs (the same numbers) key nothing
        keyed = {k: v for k, v in spec.items() if k not in ("results_dir", "force", "fused")}
        runner = get_problem_kind(spec["problem"].get("kind")).runner
        fill = resolve(runner) if runner else functools.partial(
            _fill_single, fused=bool(spec.get("fused", True)))
        with one_blas_thread():
            return store.write_run(directory, keyed, lambda tmp: fill(keyed, tmp), force,
                                   key), False
    finally:
        store.release(directory)


def _fill_single(spec: dict, directory: Path, fused: bool = True) -> dict:
    algorithm = get_algorithm(spec["algorithm"])
    params = algorithm.Params(**spec["params"])
    problem = cell_problem(spec)
    rng = run_rng(spec["seed"], spec["algorithm"], problem.name)
    # through the fused loop of (algorithm, problem kind) where one is registered and the
    # sweep chose it (``warmup.plan_fused``): the generic loop's numbers (uavbench.fused)
    result = run(algorithm, params, problem, Budget(**spec["budget"]), rng,
                 spec.get("max_redraws", 0), fused)
    check_best(problem, result.best_x, result.best_f)  # what is stored costs what it says
    store.write_curve(directory / "curve.parquet", result.trace)
    terms = {f"term_{k}": float(np.asarray(v)[0])
             for k, v in problem.terms(result.best_x[None, :]).items()}
    return {
        "experiment": spec["experiment"], "variant": spec["variant"],
        "algorithm": spec["algorithm"], "algorithm_label": algorithm.label,
        **algorithm_source(spec["algorithm"]),  # builtin/adapter/entry point: dist, version
        **problem_source(spec["problem"].get("kind")),  # builtin/entry point: dist, version
        "problem": problem.name, "encoding": spec.get("encoding") or "",
        "seed": spec["seed"], "best_f": result.best_f, **terms,
        "evaluations": result.evaluations, "evaluations_discarded": result.evaluations_discarded,
        "iterations": result.iterations, "wall_time": result.wall_time,
        **result_extras(result),  # why a run stopped early, candidates clipped, ...
        "params": json.dumps(spec["params"], sort_keys=True),
        "best_x": json.dumps(result.best_x.tolist()),
        "path": json.dumps(np.asarray(problem.decode(result.best_x)).tolist()),
        "peak_rss_mb": peak_rss_mb(),
    }


RESULT_FIELDS = ("best_x", "best_f", "evaluations", "evaluations_discarded", "iterations",
                 "wall_time", "trace")  # RunResult fields every summary row has its way


def result_extras(result: object) -> dict:
    """The run result's other scalar fields as summary columns: ``stopped`` (why a run
    ended before its budget: the wall limit ``budget.seconds``, no progress; "" if it did
    not), counts of clipped candidates and whatever else the runner records. A None
    ``stopped`` is stored as "" so the column keeps one type."""
    extras = {}
    for item in dataclasses.fields(result) if dataclasses.is_dataclass(result) else ():
        value = getattr(result, item.name)
        if item.name in RESULT_FIELDS:
            continue
        if item.name == "stopped" and value is None:
            value = ""
        if isinstance(value, np.generic):
            value = value.item()
        if value is None or isinstance(value, bool | int | float | str):
            extras[item.name] = value
    return extras


_PROBLEMS: dict[str, Problem] = {}  # a worker's problems: repr of (problem, encoding, data)


def cell_problem(spec: dict) -> Problem:
    """The spec's problem, built once per worker for the runs of a cell (the seeds of a cell
    price the same paths on the same map; a problem keeps no state between evaluations).
    The key holds the problem's fields, the encoding and the data files' sha256."""
    key = repr((spec["problem"], spec["encoding"], spec.get("data")))
    if key not in _PROBLEMS:
        if len(_PROBLEMS) >= 8:
            _PROBLEMS.clear()
        _PROBLEMS[key] = build_problem(spec["problem"], spec["encoding"])
    return _PROBLEMS[key]


def peak_rss_mb() -> float:
    """This process's peak resident memory so far, in MB.

    Linux's VmHWM belongs to the process's own address space; ``ru_maxrss`` would also count
    the parent's size at the fork that started a worker.
    """
    try:
        for line in Path("/proc/self/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
