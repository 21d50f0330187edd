"""``uavbench bench --suite``: the suite protocol against the cost of its evaluations.

Prints, in one process (with the machine, its load and its BLAS threads):

(a) every optimizer of ``experiment=suite`` on 6 of its instances that need no download
    (``SUITE_INSTANCES``) and 2 seeds, planned as ``uavbench sweep`` plans them (the
    experiment's budget, per-algorithm overrides and first variant): the wall time of each
    run as the store runs it (``runner.run``, fused loops on, BLAS on the threads
    ``specs.execute`` gives a run) against its evaluations' cost
    alone, i.e. the same counted rows evaluated again through the problem's ``evaluate``
    in swarms of the run's own iterations (one iteration's rows a call: the run's
    population), and the ratio of the sums;
(b) the native CMA-ES (``cmaes``) against pycma's (the adapter ``pycma``) on the same
    instances and seeds: wall time and final cost of each run;
(c) the cold and the warm start of one small sweep (``experiment=suite_smoke``), each in a
    fresh process: cold with an empty ``NUMBA_CACHE_DIR`` (every kernel compiled), warm again
    with the cache the cold one left; the first line each sweep printed;
(d) the store's work per run: the runs of (a) written through ``store.write_run`` (their
    curve, ``config.yaml``, ``summary.json``, manifest and the atomic rename) against the
    runs themselves, and ``specs.execute`` (the sweep's whole path: claim, run, re-check of
    the best, terms, write, release) for a few of them beyond their own run time.

Timings are ratios against a baseline measured in the same process, never assertions; on
a shared machine they move with its load (printed before and after).
"""

from __future__ import annotations

import contextlib
import os
import statistics
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from uavbench.algorithms import get_algorithm
from uavbench.experiments.runner import Budget, RunResult, run
from uavbench.experiments.seeding import run_rng

# six local instances (no download): every terrain that runs anywhere, both densities, K 10/20
SUITE_INSTANCES = ("g1-smooth-sparse-k10-0", "g1-smooth-dense-k20-1", "g1-rough-sparse-k20-0",
                   "g1-rough-dense-k10-2", "g1-jacksboro-sparse-k10-1",
                   "g1-jacksboro-dense-k20-2")
EXECUTED = 10   # runs of (a) executed again through the sweep's whole path in (d)
SECTIONS = "abcd"


@dataclass(frozen=True)
class SuiteSize:
    """What ``bench --suite`` runs; the defaults are the issue's measurement."""

    instances: int = 6                    # the first of SUITE_INSTANCES
    seeds: int = 2                        # seeds 0 .. seeds - 1
    evaluations: int | None = None        # None: the experiment's budget (20,000)
    algorithms: tuple[str, ...] = ()      # (): the experiment's sweep.algorithms
    experiment: str = "suite"
    sweep: str = "suite_smoke"            # the sweep of (c)
    sections: str = "abcd"                # which of (a)-(d) to print


    def __post_init__(self) -> None:
        if not 1 <= self.instances <= len(SUITE_INSTANCES):
            raise ValueError(f"bench --suite-instances: expected 1 to {len(SUITE_INSTANCES)}, "
                             f"got {self.instances}")
        if self.seeds < 1:
            raise ValueError(f"bench --suite-seeds: expected an integer >= 1, got {self.seeds}")
        if self.evaluations is not None and self.evaluations < 1:
            raise ValueError(f"bench --suite-evaluations: expected an integer >= 1, got "
                             f"{self.evaluations}")
        if not self.sections or set(self.sections) - set(SECTIONS):
            raise ValueError(f"bench --suite-sections: expected letters of {SECTIONS!r}, got "
                             f"{self.sections!r}")


@dataclass
class Timed:
    """One run of (a) or (b): its spec, its result, its wall and its rows' cost alone."""

    spec: dict
    result: RunResult
    wall: float
    alone: float
    same: bool                            # the recorded (ask/tell) run gave the same numbers


def bench(size: SuiteSize) -> None:
    """Sections (a)-(d) (those of ``size.sections``), printed in order; (b) and (d) use the
    runs of (a)."""
    print(f"blas: {blas_threads()} in this process (the runs below: as specs.execute runs "
          f"them); load average {os.getloadavg()[0]:.1f} at the start\n")
    wanted = set(size.sections)
    with tempfile.TemporaryDirectory() as tmp:
        timed: list[Timed] = []
        if wanted & set("abd"):
            specs = plan_specs(size, tmp, native="b" in wanted)
            algorithms = list(dict.fromkeys(s["algorithm"] for s in specs))
            ours = [a for a in algorithms if a != "pycma"]
            timed = wall_against_cost(size, [s for s in specs if s["algorithm"] in ours])
        if "b" in wanted:
            native_against_pycma(timed, [s for s in specs if s["algorithm"] == "pycma"])
        if "c" in wanted:
            cold_and_warm(size.sweep)
        if "d" in wanted:
            store_time(timed, Path(tmp) / "store")
    print(f"load average {os.getloadavg()[0]:.1f} at the end")


# ---- planning ------------------------------------------------------------------------------


def plan_specs(size: SuiteSize, results_dir: str, native: bool = True) -> list[dict]:
    """The runs of (a) and (b), planned as ``uavbench sweep`` plans them (its first variant);
    with ``native`` (section (b)) cmaes's runs, and pycma's where pycma is installed, added."""
    from uavbench.experiments.multirun import plan

    overrides = [f"experiment={size.experiment}", "n_jobs=1", f"results_dir={results_dir}",
                 f"sweep.problems=[{','.join(SUITE_INSTANCES[:size.instances])}]",
                 f"sweep.seeds=[{','.join(str(s) for s in range(size.seeds))}]"]
    if size.evaluations is not None:
        overrides += ["budget.iterations=null", f"budget.evaluations={size.evaluations}"]
    algorithms = list(size.algorithms) or experiment_algorithms(size.experiment)
    if native and "cmaes" not in algorithms:
        algorithms.insert(0, "cmaes")
    if native and "pycma" not in algorithms and pycma():
        algorithms.append("pycma")
    specs = plan(overrides + [f"sweep.algorithms=[{','.join(algorithms)}]"])[2]
    first = specs[0]["variant"]
    return [s for s in specs if s["variant"] == first]


def experiment_algorithms(experiment: str) -> list[str]:
    """The experiment config's ``sweep.algorithms``."""
    import yaml

    from uavbench.paths import configs_dir

    path = configs_dir() / "experiment" / f"{experiment}.yaml"
    if not path.is_file():
        raise ValueError(f"bench --suite: no experiment {experiment!r} ({path} is not a file)")
    return list((yaml.safe_load(path.read_text()).get("sweep") or {}).get("algorithms") or [])


def pycma() -> bool:
    try:
        import cma  # noqa: F401
    except ImportError:
        return False
    return True


# ---- (a) ----------------------------------------------------------------------------------


class _Recorded:
    """The problem, keeping a copy of every batch it prices (the generic ask/tell loop)."""

    def __init__(self, problem):
        self.problem, self.name, self.batches = problem, problem.name, []
        self.dim, self.bounds = problem.dim, problem.bounds

    def evaluate(self, X):
        self.batches.append(np.array(X, dtype=np.float64))
        return self.problem.evaluate(X)


def spec_problem(spec: dict):
    from uavbench.experiments.specs import cell_problem

    return cell_problem(spec)


def run_spec(spec: dict, problem=None, fused: bool = True) -> RunResult:
    """The run of ``spec`` as the store runs it (``specs._fill_single``'s call, with BLAS
    on one thread as ``specs.execute`` holds it), untimed."""
    algorithm = get_algorithm(spec["algorithm"])
    params = algorithm.Params(**spec["params"])
    problem = problem if problem is not None else spec_problem(spec)
    with store_blas():
        return run(algorithm, params, problem, Budget(**spec["budget"]),
                   run_rng(spec["seed"], spec["algorithm"], problem.name),
                   spec.get("max_redraws", 0), fused)


def store_blas():
    """The BLAS threads ``specs.execute`` runs a run with (one, where the store limits them;
    else as this process has them)."""
    from uavbench.experiments import specs

    limit = getattr(specs, "one_blas_thread", None)
    return limit() if limit is not None else contextlib.nullcontext()


def iteration_swarms(batches: list[np.ndarray], trace: dict) -> list[np.ndarray]:
    """The counted rows of a run in swarms of its iterations: the first population, then
    each iteration's rows (``trace["evaluations"]``'s steps). A run that discarded or redrew
    rows is priced in its batches as asked."""
    rows = np.concatenate(batches) if batches else np.empty((0, 0))
    counts = np.diff(np.asarray(trace["evaluations"]), prepend=0)
    if rows.shape[0] != int(counts.sum()):
        return batches
    edges = np.cumsum(counts)[:-1]
    return [swarm for swarm in np.split(rows, edges) if swarm.shape[0]]


def cost_alone(problem, swarms: list[np.ndarray]) -> float:
    """Seconds to evaluate ``swarms`` through the problem alone, one call a swarm."""
    t0 = time.perf_counter()
    for X in swarms:
        problem.evaluate(X)
    return time.perf_counter() - t0


def time_spec(spec: dict) -> Timed:
    """Warm (a 2-iteration run compiles what the run needs), record the rows (ask/tell),
    then the run as the store runs it, then its rows alone."""
    problem = spec_problem(spec)
    warm = {**spec, "budget": {"iterations": 2, "evaluations": None}}
    run_spec(warm, problem)
    recorded = _Recorded(problem)
    told = run_spec(spec, recorded, fused=False)
    swarms = iteration_swarms(recorded.batches, told.trace)
    t0 = time.perf_counter()
    result = run_spec(spec, problem)
    wall = time.perf_counter() - t0
    alone = cost_alone(problem, swarms)
    same = result.best_f == told.best_f and np.array_equal(result.best_x, told.best_x)
    return Timed(spec, result, wall, alone, same)


def wall_against_cost(size: SuiteSize, specs: Sequence[dict]) -> list[Timed]:
    first = specs[0]
    budget = first["budget"]
    seeds = sorted({s["seed"] for s in specs})
    problems = list(dict.fromkeys(s["problem"]["name"] for s in specs))
    print(f"(a) run wall against its evaluations' cost alone: experiment={size.experiment} "
          f"(variant {first['variant']}), {len(problems)} instances x {len(seeds)} seeds, "
          f"budget {_budget(budget)}, initial redraws {first.get('max_redraws', 0)}")
    print(f"  {'algorithm':22s} {'runs':>5s} {'evaluations':>12s} {'wall s':>8s} "
          f"{'cost alone s':>13s} {'wall/cost':>10s} {'median cost':>12s} {'feasible':>9s}")
    timed, by_algorithm = [], defaultdict(list)
    for spec in specs:
        one = time_spec(spec)
        timed.append(one)
        by_algorithm[spec["algorithm"]].append(one)
    for name, runs in by_algorithm.items():
        print(_row(get_algorithm(name).label, runs))
    print(_row("all (the sweep's runs)", timed))
    print("  wall: runner.run as the store runs it (fused loops on, BLAS threads as execute"
          " holds them);\n  cost alone: the same counted rows through the problem's evaluate,"
          " one iteration's rows\n  a call; median cost over the runs (inf: none feasible);"
          " a run whose ask/tell twin differs\n  is flagged\n")
    return timed


def _row(label: str, runs: list[Timed]) -> str:
    wall = sum(r.wall for r in runs)
    alone = sum(r.alone for r in runs)
    costs = [r.result.best_f for r in runs]
    feasible = np.mean(np.isfinite(costs))
    flag = "" if all(r.same for r in runs) else "  DIFFERENT from ask/tell"
    return (f"  {label:22s} {len(runs):5d} {sum(r.result.evaluations for r in runs):12,d} "
            f"{wall:8.2f} {alone:13.3f} {wall / max(alone, 1e-12):10.1f} "
            f"{statistics.median(costs):12.1f} {feasible:9.0%}{flag}")


def _budget(budget: dict) -> str:
    parts = [f"{budget[k]:,} {k}" for k in ("evaluations", "iterations") if budget.get(k)]
    return " / ".join(parts)


# ---- (b) ----------------------------------------------------------------------------------


def native_against_pycma(timed: list[Timed], pycma_specs: Sequence[dict]) -> None:
    print("(b) the native CMA-ES against pycma's (the adapter pycma), the same instances and"
          " seeds")
    if not pycma_specs:
        print("  pycma: not installed (pip install 'uavbench[adapters]')\n")
        return
    native = {(t.spec["problem"]["name"], t.spec["seed"]): t for t in timed
              if t.spec["algorithm"] == "cmaes"}
    print(f"  {'instance':26s} {'seed':>4s} {'cmaes s':>8s} {'pycma s':>8s} "
          f"{'pycma/cmaes':>12s} {'cmaes cost':>11s} {'pycma cost':>11s}")
    walls = {"cmaes": 0.0, "pycma": 0.0}
    outcomes = {"lower": 0, "equal": 0, "higher": 0}
    for spec in pycma_specs:
        key = (spec["problem"]["name"], spec["seed"])
        ours = native.get(key)
        if ours is None:
            continue
        problem = spec_problem(spec)
        run_spec({**spec, "budget": {"iterations": 2, "evaluations": None}}, problem)
        t0 = time.perf_counter()
        theirs = run_spec(spec, problem)
        wall = time.perf_counter() - t0
        walls["cmaes"] += ours.wall
        walls["pycma"] += wall
        outcomes["lower" if ours.result.best_f < theirs.best_f else
                 "equal" if ours.result.best_f == theirs.best_f else "higher"] += 1
        print(f"  {key[0]:26s} {key[1]:4d} {ours.wall:8.2f} {wall:8.2f} "
              f"{wall / ours.wall:12.1f} {ours.result.best_f:11.1f} {theirs.best_f:11.1f}")
    print(f"  total: cmaes {walls['cmaes']:.1f} s, pycma {walls['pycma']:.1f} s (pycma / cmaes "
          f"x{walls['pycma'] / max(walls['cmaes'], 1e-12):.1f}); cmaes's final cost lower in "
          f"{outcomes['lower']}, equal in {outcomes['equal']} (inf: neither feasible), higher "
          f"in {outcomes['higher']} of {sum(outcomes.values())} runs")
    print("  cmaes: this suite's defaults (sigma0 0.3 of the box, repair, IPOP); pycma: the"
          " adapter's\n  (sigma0 0.25 of the box, BoundTransform, no restarts)\n")


# ---- (c) ----------------------------------------------------------------------------------


def cold_and_warm(experiment: str) -> None:
    """The sweep ``experiment`` twice in fresh processes: an empty numba cache, then the
    cache it left (each into a fresh results directory). Each one's wall, and its CPU time
    (the sweep's and its workers' user + system): on a machine others load, the CPU ratio
    is the steadier measure of what the compile costs."""
    print(f"(c) cold and warm start of `uavbench sweep experiment={experiment}` (a fresh process"
          " each, fresh results)")
    with tempfile.TemporaryDirectory() as cache:
        walls, cpus, firsts = {}, {}, {}
        for label in ("cold", "warm"):
            with tempfile.TemporaryDirectory() as results:
                walls[label], cpus[label], firsts[label] = sweep_once(experiment, results, cache)
    print(f"  cold (empty NUMBA_CACHE_DIR): {walls['cold']:.1f} s; warm (the cache the cold one"
          f" left): {walls['warm']:.1f} s;\n  cold / warm: x{walls['cold'] / walls['warm']:.2f}")
    print(f"  CPU time, the sweep and its workers: cold {cpus['cold']:.1f} s, warm "
          f"{cpus['warm']:.1f} s, x{cpus['cold'] / max(cpus['warm'], 1e-9):.2f}")
    for label in ("cold", "warm"):
        print(f"  first line of the {label} sweep: {firsts[label]!r}")
    print()


def sweep_once(experiment: str, results: str, cache: str) -> tuple[float, float, str]:
    """One sweep in a fresh process with ``cache`` as numba's cache: (wall s, CPU s of the
    process and the workers it waited for, its first line)."""
    import resource

    args = [sys.executable, "-m", "uavbench.experiments.sweep", f"experiment={experiment}",
            f"results_dir={results}", "progress=false"]
    env = {**os.environ, "NUMBA_CACHE_DIR": cache}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run(args, cwd=results, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if out.returncode != 0:
        raise RuntimeError(f"bench --suite: the sweep {' '.join(args[2:])} failed:\n"
                           f"{out.stderr[-2000:]}")
    lines = (out.stdout + out.stderr).strip().splitlines()
    return wall, cpu, lines[0] if lines else ""


# ---- (d) ----------------------------------------------------------------------------------


def store_time(timed: list[Timed], results_dir: Path) -> None:
    """The runs of (a) written through ``store.write_run``; a few executed whole."""
    from uavbench.experiments import store
    from uavbench.experiments.specs import execute

    print(f"(d) the store's work per run: the {len(timed)} runs of (a) written through"
          " store.write_run")
    writes, runs = [], []
    for index, one in enumerate([timed[0], *timed]):  # the first write once untimed: imports
        spec = {**one.spec, "results_dir": str(results_dir / ("warm" if index == 0 else "a"))}
        keyed = {k: v for k, v in spec.items() if k not in ("results_dir", "force")}
        row = _row_of(one, spec_problem(spec))
        directory = store.run_dir(Path(spec["results_dir"]), spec)

        def fill(tmp: Path, result=one.result, row=row) -> dict:
            store.write_curve(tmp / "curve.parquet", result.trace)
            return row

        t0 = time.perf_counter()
        store.write_run(directory, keyed, fill)
        if index:
            writes.append(time.perf_counter() - t0)
            runs.append(one.wall)
    per_write, per_run = 1e3 * statistics.mean(writes), 1e3 * statistics.mean(runs)
    print(f"  write_run (curve.parquet, config.yaml, summary.json, manifest, rename): "
          f"{per_write:.1f} ms a run\n  (median {1e3 * statistics.median(writes):.1f} ms), "
          f"against {per_run:.0f} ms a run of the runs themselves: {per_write / per_run:.1%}")
    beyond = []
    for one in timed[:EXECUTED]:
        spec = {**one.spec, "results_dir": str(results_dir / "executed"), "force": False}
        t0 = time.perf_counter()
        row, _ = execute(spec)
        beyond.append(time.perf_counter() - t0 - float(row["wall_time"]))
    print(f"  specs.execute beyond the run (claim, is_done, re-check of the best, terms,"
          f" write_run, release):\n  {1e3 * statistics.mean(beyond):.1f} ms a run over "
          f"{len(beyond)} runs\n")


def _row_of(one: Timed, problem) -> dict:
    """A summary row shaped as the sweep's (``specs._fill_single``), its values computed."""
    import json

    spec, result = one.spec, one.result
    terms = {f"term_{k}": float(np.asarray(v)[0])
             for k, v in problem.terms(result.best_x[None, :]).items()}
    return {"experiment": spec["experiment"], "variant": spec["variant"],
            "algorithm": spec["algorithm"], "problem": problem.name, "seed": spec["seed"],
            "best_f": result.best_f, **terms, "evaluations": result.evaluations,
            "evaluations_discarded": result.evaluations_discarded,
            "iterations": result.iterations, "wall_time": result.wall_time,
            "params": json.dumps(spec["params"], sort_keys=True),
            "best_x": json.dumps(result.best_x.tolist()),
            "path": json.dumps(np.asarray(problem.decode(result.best_x)).tolist())}


# ---- the machine -----------------------------------------------------------------------------


def blas_threads() -> str:
    """The BLAS libraries and their threads (threadpoolctl, where installed)."""
    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return "threads unknown (threadpoolctl not installed)"
    found = [f"{i['internal_api']} {i['num_threads']} threads" for i in threadpool_info()
             if i.get("user_api") == "blas"]
    return ", ".join(found) or "none found"
