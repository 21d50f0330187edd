"""Speed, side by side: ``uavbench bench [--data-dir DIR] [--protocol]``.

Prints, in one process and one session, with the machine and the package versions:

1. this suite's PSO on scenario 1 (N = 500, T = 150) against mealpy's OriginalPSO on the
   same objective and budget, one path per call as mealpy evaluates: wall-time ratio and
   the final costs of both;
2. the same against pyswarms' GlobalBestPSO with its swarm-at-once objective;
3. evaluations per second of every registered algorithm as the stores run it (through its
   fused loop where ``uavbench.fused`` has one) and asked and told, and the share of the
   wall time spent in the cost (the rest is the optimizer's own work);
4. how the cost grows with the work: K waypoints, threats, swarm size;
5. peak resident memory of one run (a fresh process), and with ``--protocol`` the wall
   time and peak memory of the full ``table2`` protocol (8 x 4 x 50 runs) on this machine;
   with ``--baseline PYTHON`` too, the same protocol run by another install's interpreter
   (another checkout in its own virtual environment), in turn with this one.

With ``--suite`` it prints the suite's sections instead (``experiments/bench/suite.py``):
every optimizer's run wall against its evaluations' cost alone on 6 suite instances, the
native CMA-ES against pycma's, the cold and warm start of one small sweep and the store's
work per run (``--suite-instances``, ``--suite-seeds``, ``--suite-evaluations``,
``--suite-algorithms``, ``--suite-sweep`` size it; ``--suite-sections a`` prints (a) alone).

Timings are ratios against a baseline measured in the same process, never assertions.
The peers come from ``pip install -e ".[bench]"`` (mealpy pins numpy <= 1.26: use a
separate virtual environment for it).
"""

from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from functools import partial
from importlib import metadata
from pathlib import Path

import numpy as np

from uavbench.algorithms import ALGORITHMS
from uavbench.checks import ArgumentParser
from uavbench.experiments.runner import Budget, run
from uavbench.experiments.seeding import run_rng
from uavbench.fused import fused_loop
from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> None:
    parser = ArgumentParser(prog="uavbench bench", description=__doc__,
                            formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data-dir", default=None, help="directory of the Christmas Island DEMs")
    parser.add_argument("--iterations", type=int, default=150)
    parser.add_argument("--protocol", action="store_true", help="also time the table2 protocol")
    parser.add_argument("--skip-peers", action="store_true")
    parser.add_argument("--baseline", default=None, metavar="PYTHON",
                        help="with --protocol: also time it with another install's python")
    parser.add_argument("--pool", action="store_true",
                        help="also time 384 short runs with n_jobs = 1 and 2")
    parser.add_argument("--suite", action="store_true",
                        help="the suite's sections only: run wall against cost alone, cmaes "
                             "against pycma, cold and warm start, store time")
    parser.add_argument("--suite-instances", type=int, default=6, metavar="N",
                        help="with --suite: how many of its 6 local instances (default 6)")
    parser.add_argument("--suite-seeds", type=int, default=2, metavar="N",
                        help="with --suite: seeds 0 .. N-1 (default 2)")
    parser.add_argument("--suite-evaluations", type=int, default=None, metavar="N",
                        help="with --suite: the evaluation budget (default: the suite's)")
    parser.add_argument("--suite-algorithms", default=None, metavar="A,B",
                        help="with --suite: the optimizers (default: the suite's; with (b), "
                             "cmaes and, where installed, pycma are always added)")
    parser.add_argument("--suite-sweep", default="suite_smoke", metavar="EXPERIMENT",
                        help="with --suite: the sweep started cold and warm (default "
                             "suite_smoke)")
    parser.add_argument("--suite-sections", default="abcd", metavar="LETTERS",
                        help="with --suite: which sections to print, e.g. a (default abcd; "
                             "b and d time the runs of a)")
    args = parser.parse_args(argv)
    if args.suite:
        from uavbench.experiments.bench.suite import SuiteSize, bench

        try:
            size = SuiteSize(instances=args.suite_instances, seeds=args.suite_seeds,
                             evaluations=args.suite_evaluations, sweep=args.suite_sweep,
                             sections=args.suite_sections,
                             algorithms=tuple(a for a in (args.suite_algorithms or "").split(",")
                                              if a))
        except ValueError as error:
            parser.error(str(error))
        print(machine())
        bench(size)
        return
    problem, note = scenario_problem("s1", args.data_dir)
    print(machine())
    print(f"problem: {problem.name} {note}; N = 500, T = {args.iterations}\n")
    budget = Budget(iterations=args.iterations)
    ours = time_ours(problem, budget)
    if not args.skip_peers:
        peers(problem, budget, ours)
    registry(problem, budget, args.data_dir)
    batching(budget)
    scaling(problem, args.data_dir)
    memory(problem.name, args.data_dir)
    if args.pool:
        pool()
    if args.protocol:
        protocol(args.data_dir, args.baseline)


# ---- setup -------------------------------------------------------------------------------


def scenario_problem(name: str, data_dir: str | None, **extra):
    """Scenario ``name`` (Christmas Island); falls back to its embedded twin without the DEM."""
    fields = {**read_config(name), "data_dir": data_dir, **extra}
    try:
        return build_problem(fields), "(Christmas Island DEM)"
    except ValueError as error:
        if "download" not in str(error) and "not found" not in str(error).lower():
            raise
        twin = "e" + name[1:]
        fields = {**read_config(twin), "data_dir": data_dir, **extra}
        return build_problem(fields), f"(embedded DEM: {name}'s DEM was not found)"


def machine() -> str:
    cpu = platform.processor() or "unknown CPU"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    versions = []
    for package in ("numpy", "numba", "scipy", "mealpy", "pyswarms"):
        try:
            versions.append(f"{package} {metadata.version(package)}")
        except metadata.PackageNotFoundError:
            versions.append(f"{package} absent")
    return (f"machine: {cpu}, {cores} cores, Python {platform.python_version()}, "
            f"{platform.system()} {platform.machine()}\nversions: {', '.join(versions)}")


def timed(fn, *args):
    t0 = time.perf_counter()
    out = fn(*args)
    return out, time.perf_counter() - t0


def time_ours(problem, budget: Budget) -> tuple[float, float]:
    pso = ALGORITHMS["pso"]
    run(pso, replace(pso.Params(), population_size=20), problem, Budget(iterations=2),
        run_rng(0, "pso", problem.name))  # warm-up: compile the kernel
    result, wall = timed(run, pso, pso.Params(), problem, budget, run_rng(0, "pso", problem.name))
    return wall, result.best_f


# ---- 1, 2: the peers ---------------------------------------------------------------------


def peers(problem, budget: Budget, ours: tuple[float, float]) -> None:
    lower, upper = problem.bounds
    wall, best = ours
    print("1-2. PSO against the libraries users would pick instead (same objective, budget)")
    print(f"  {'implementation':44s} {'wall s':>9s} {'ratio':>8s} {'final cost':>12s}")
    print(f"  {'uavbench pso (swarm at once)':44s} {wall:9.3f} {1.0:8.1f} {best:12.2f}")
    try:
        from mealpy import PSO, FloatVar

        def one_path(x):
            return float(problem.evaluate(np.asarray(x)[None, :])[0])

        model = PSO.OriginalPSO(epoch=budget.iterations, pop_size=500, c1=1.5, c2=1.5, w=0.4)
        task = {"obj_func": one_path, "bounds": FloatVar(lb=lower, ub=upper), "minmax": "min",
                "log_to": None}
        solution, peer_wall = timed(lambda: model.solve(task, seed=0))
        print(f"  {'mealpy OriginalPSO (one path per call)':44s} {peer_wall:9.3f} "
              f"{peer_wall / wall:8.1f} {solution.target.fitness:12.2f}")
    except ImportError:
        print("  mealpy: not installed (pip install -e '.[bench]' in its own venv)")
    try:
        import pyswarms

        options = {"c1": 1.5, "c2": 1.5, "w": 0.4}
        optimizer = pyswarms.single.GlobalBestPSO(n_particles=500, dimensions=problem.dim,
                                                  options=options, bounds=(lower, upper))
        def finite(X):  # pyswarms loses its best position when every cost is inf
            return np.minimum(problem.evaluate(X), 1e15)

        (cost, _), peer_wall = timed(lambda: optimizer.optimize(finite,
                                                                iters=budget.iterations,
                                                                verbose=False))
        print(f"  {'pyswarms GlobalBestPSO (swarm at once)':44s} {peer_wall:9.3f} "
              f"{peer_wall / wall:8.1f} {cost:12.2f}")
    except ImportError:
        print("  pyswarms: not installed (pip install -e '.[bench]')")
    print("  ratio = peer wall time / uavbench wall time; peers use w = 0.4 (their default"
          " form), uavbench w = 1 damped 0.98 (Table 1)\n")


# ---- 3: every algorithm -------------------------------------------------------------------


class _Recorded:
    """Wraps a problem and keeps a copy of every swarm it is asked to price (no row kernel:
    the algorithm asks and tells)."""

    def __init__(self, problem):
        self.problem, self.name, self.swarms = problem, problem.name, []
        self.dim, self.bounds = problem.dim, problem.bounds

    def evaluate(self, X):
        self.swarms.append(np.array(X, dtype=np.float64))
        return self.problem.evaluate(X)


def cost_alone(problem, swarms: list[np.ndarray], evaluations: int) -> float:
    """Seconds to price a run's rows again through ``problem.evaluate``, in the run's order,
    scaled to its counted evaluations (speculation's discarded rows are priced too, then
    scaled out): the cost of the run's evaluations without the optimizer around them."""
    rows = sum(X.shape[0] for X in swarms)
    t0 = time.perf_counter()
    for X in swarms:
        problem.evaluate(X)
    return (time.perf_counter() - t0) * evaluations / rows


REPEATS = 5  # timed runs and replays per algorithm, in turn: the best of each (a noisy VM)


def registry(problem, budget: Budget, data_dir: str | None) -> None:
    print("3. every registered algorithm as the stores run it (fused loops on) against the same"
          f" run asked and told;\n  best of {REPEATS} rounds of the two runs and the replay, after"
          " a 2-iteration warm-up run")
    print(f"  {'algorithm':24s} {'fused':>6s} {'wall ms':>8s} {'ask/tell':>9s} {'ratio':>6s} "
          f"{'evals':>7s} {'evals/s':>9s} {'in cost':>8s} {'discarded':>10s} {'ask/tell':>9s} "
          f"{'final cost':>11s}")
    for key, algorithm in ALGORITHMS.items():
        encoding = "spherical" if key == "spso" else "cartesian"
        target = problem if encoding == problem.encoding.name else \
            build_problem({**_fields(problem, data_dir), "encoding": encoding})
        params, rng = algorithm.Params(), partial(run_rng, 0, key, problem.name)
        run(algorithm, params, target, Budget(iterations=2), rng(), 1000)  # compile
        # the same run asked and told, its swarms recorded, to price them again alone
        recorded = _Recorded(target)
        told = run(algorithm, params, recorded, budget, rng(), 1000, fused=False)
        walls, alones = {True: [], False: []}, []
        for _ in range(REPEATS):  # the run, asked and told, its rows alone: in turn, each round
            for fused in (True, False):
                result, wall = timed(run, algorithm, params, target, budget, rng(), 1000, fused)
                walls[fused].append(wall)
                if fused:
                    stored = result
            alones.append(cost_alone(target, recorded.swarms, stored.evaluations))
        wall, told_wall, alone = min(walls[True]), min(walls[False]), min(alones)
        same = stored.best_f == told.best_f and np.array_equal(stored.best_x, told.best_x)
        has_loop = "yes" if fused_loop(key, target) is not None else "no"
        print(f"  {algorithm.label:24s} {has_loop:>6s} {wall * 1e3:8.1f} {told_wall * 1e3:9.1f} "
              f"{told_wall / wall:6.2f} {stored.evaluations:7d} {stored.evaluations / wall:9.0f} "
              f"{alone / wall:8.0%} {stored.evaluations_discarded:10d} "
              f"{told.evaluations_discarded:9d} "
              f"{stored.best_f:11.2f}{'' if same else '  DIFFERENT from ask/tell'}")
    print("  fused: whether uavbench.fused has a loop for it on this problem; ask/tell: the same"
          " run\n  through the generic loop; ratio = ask/tell wall / wall. in cost: the run's"
          " evaluations priced\n  again alone, in order, through the problem's evaluate, as a"
          " share of the wall time; the rest\n  is the optimizer's own work. discarded: rows"
          " evaluated speculatively and thrown away unseen\n  (the exact asynchronous updates"
          " of SPSO and DE speculate in the generic loop). A run that\n  differs from"
          " ask/tell's is flagged.\n")


def batching(budget: Budget) -> None:
    """The exact groups' overhead on a cheap problem (a 30-D sphere: no fused loop), against
    speculation: the same numbers, every row counted against fewer, larger asks."""
    from uavbench.problems import Sphere

    print("3b. exact groups against speculation on a cheap problem (sphere, D = 30, N = 500;"
          f" best of {REPEATS})")
    print(f"  {'algorithm':24s} {'exact ms':>9s} {'specul. ms':>11s} {'ratio':>6s} "
          f"{'discarded':>10s} {'same':>5s}")
    for key, fields in (("de", {}), ("spso", {})):
        algorithm = ALGORITHMS[key]
        exact = algorithm.Params(**fields)
        speculative = replace(exact, batching="speculative")
        walls, results = {}, {}
        for label, params in (("exact", exact), ("speculative", speculative)):
            times = []
            for _ in range(REPEATS):
                result, wall = timed(run, algorithm, params, Sphere(dim=30), budget,
                                     run_rng(0, key, "sphere"))
                times.append(wall)
            walls[label], results[label] = min(times), result
        same = results["exact"].best_f == results["speculative"].best_f
        print(f"  {algorithm.label:24s} {walls['exact'] * 1e3:9.1f} "
              f"{walls['speculative'] * 1e3:11.1f} {walls['exact'] / walls['speculative']:6.2f} "
              f"{results['speculative'].evaluations_discarded:10d} {str(same):>5s}")
    print("  ratio = exact wall / speculative wall; discarded: the speculative run's rows thrown"
          " away\n  (the exact run discards none)\n")


def _fields(problem, data_dir: str | None) -> dict:
    s = problem.scenario
    return {"kind": "terrain", "name": s.name, "dem": s.dem, "data_dir": data_dir,
            "start": s.start.tolist(),
            "end": s.end.tolist(), "threats": s.threats.tolist(),
            "z_bounds": list(s.z_bounds), "cost": problem.cost,
            "encoding": problem.encoding.name, "waypoints": problem.waypoints}


# ---- 4: how the cost grows -----------------------------------------------------------------


def evals_per_second(problem, n: int, repeat: float = 0.3, every_term: bool = False) -> float:
    """Paths per second on random swarms; ``every_term``: no early exit at the first inf."""
    rng = np.random.default_rng(0)
    lower, upper = problem.bounds
    X = lower + (upper - lower) * rng.random((n, problem.dim))
    cost = problem.terms if every_term else problem.evaluate
    cost(X)
    count, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < repeat:
        cost(X)
        count += n
    return count / (time.perf_counter() - t0)


def scaling(problem, data_dir: str | None) -> None:
    base = _fields(problem, data_dir)
    print("4. cost growth (spso cost, Cartesian, every term computed; time per path and its"
          " ratio to the first column)")
    for label, variants in (
        ("waypoints K", [(k, {"waypoints": k}) for k in (5, 10, 20, 40)]),
        ("threats", [(t, {"threats": _more_threats(problem, t)}) for t in (6, 12, 24, 48)]),
    ):
        rows = [(value, evals_per_second(build_problem({**base, **extra}), 500, every_term=True))
                for value, extra in variants]
        cells = [f"{value}: {1e6 / rate:6.2f} us/path (x{rows[0][1] / rate:4.1f})"
                 for value, rate in rows]
        print(f"  {label:12s} " + "  ".join(cells))
    from uavbench.experiments.bench.cost import rate

    # the same 5,000 random paths as swarms of 50, 500 and 5,000 (one small swarm priced
    # again and again would stay in cache and flatter the small sizes)
    lower, upper = problem.bounds
    X = lower + (upper - lower) * np.random.default_rng(0).random((5000, problem.dim))
    rates = {50: 0.0, 500: 0.0, 5000: 0.0}
    for _ in range(5):  # interleaved, best of each
        for n in rates:
            rates[n] = max(rates[n], rate(_in_swarms_of(problem.evaluate, n), X, 2))
    cells = [f"{n}: {value:10,.0f} paths/s" for n, value in rates.items()]
    print("  swarm size (evaluate, the same 5,000 random paths) " + "  ".join(cells) +
          f"  (5000 / 500: x{rates[5000] / rates[500]:.2f})")
    near_feasible(problem, data_dir)


def near_feasible(problem, data_dir: str | None) -> None:
    """Paths/s on small perturbations of a feasible detour (bench-cost's ``near`` swarm)."""
    from uavbench.experiments.bench.cost import DETOUR, E_SCALE, rate, swarms

    detour = DETOUR if problem.name.startswith("s") else DETOUR * [E_SCALE, E_SCALE, 1.0]
    for encoding in ("cartesian", "spherical"):
        target = problem if encoding == problem.encoding.name else \
            build_problem({**_fields(problem, data_dir), "encoding": encoding})
        # the same 5,000 paths priced as ten swarms of 500 and as one of 5,000 (the first 500
        # rows alone, priced again and again, would stay in cache and flatter N = 500)
        X = swarms(target, detour, 5000, np.random.default_rng(0))["near"]
        finite = float(np.isfinite(target.evaluate(X)).mean())
        rates = {500: 0.0, 5000: 0.0}
        for _ in range(5):  # interleaved, best of each: the machine's load moves both alike
            for n in rates:
                rates[n] = max(rates[n], rate(_in_swarms_of(target.evaluate, n), X, 2))
        print(f"  near-feasible {encoding:10s} ({finite:.0%} finite) N = 500: {rates[500]:10,.0f}"
              f" paths/s  N = 5000: {rates[5000]:10,.0f} paths/s  (5000 / 500:"
              f" x{rates[5000] / rates[500]:.2f})")
    print()


def _in_swarms_of(evaluate, n: int):
    """``evaluate`` applied to consecutive swarms of ``n`` rows of its input."""
    def priced(X: np.ndarray) -> None:
        for start in range(0, X.shape[0], n):
            evaluate(X[start:start + n])
    return priced


def _more_threats(problem, count: int) -> list[list[float]]:
    """``count`` threats: the scenario's, then small ones on a grid away from start and end."""
    s = problem.scenario
    threats = [list(t) for t in s.threats.tolist()]
    rows, cols = problem.dem.shape
    grid = np.stack(np.meshgrid(np.linspace(0.1, 0.9, 12) * cols, np.linspace(0.1, 0.9, 12) * rows),
                    axis=-1).reshape(-1, 2)
    for cx, cy in grid:
        if len(threats) >= count:
            break
        if min(np.hypot(cx - s.start[0], cy - s.start[1]),
               np.hypot(cx - s.end[0], cy - s.end[1])) > 40:
            threats.append([float(cx), float(cy), 10.0])
    return threats[:count]


# ---- 5: memory and the whole protocol -------------------------------------------------------


def memory(name: str, data_dir: str | None) -> None:
    code = ("import sys; from uavbench.experiments.bench.protocol import _one_run; "
            "_one_run(sys.argv[1], sys.argv[2] if len(sys.argv) > 2 else None)")
    args = [sys.executable, "-c", code, name] + ([data_dir] if data_dir else [])
    out = subprocess.run(args, cwd=ROOT, check=True, capture_output=True, text=True).stdout
    print(f"5. peak resident memory of one fwlpso run in a fresh process: {float(out):.0f} MB")


def _one_run(name: str, data_dir: str | None) -> None:
    from uavbench.experiments.specs import peak_rss_mb

    problem, _ = scenario_problem(name, data_dir)
    algorithm = ALGORITHMS["fwlpso"]
    run(algorithm, algorithm.Params(), problem, Budget(150), run_rng(0, "fwlpso", problem.name),
        max_redraws=1000)
    print(peak_rss_mb())


def pool() -> None:
    """384 short runs (table2_embedded, 6 seeds, T = 10) in a fresh sweep, n_jobs = 1 and 2."""
    walls = {}
    for n_jobs in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            args = [sys.executable, "-m", "uavbench.experiments.sweep",
                    "experiment=table2_embedded", "budget.iterations=10", "sweep.seeds.stop=6",
                    f"results_dir={tmp}", "progress=false", f"n_jobs={n_jobs}"]
            t0 = time.perf_counter()
            subprocess.run(args, cwd=ROOT, check=True, capture_output=True, text=True)
            walls[n_jobs] = time.perf_counter() - t0
    print(f"   384 short runs (planning included): n_jobs = 1 {walls[1]:.1f} s, n_jobs = 2 "
          f"{walls[2]:.1f} s (2 / 1: x{walls[2] / walls[1]:.2f}); load average now "
          f"{os.getloadavg()[0]:.1f}")


PROTOCOL_JOBS = 2  # the protocol's workers (configs/config.yaml's default n_jobs)
PHASES = re.compile(r"planned in ([0-9.]+) s, run in ([0-9.]+) s, collected in ([0-9.]+) s")


def sweep_phases(line: str) -> tuple[float, float, float] | None:
    """The seconds a sweep's last line gives its planning, its pool and its collecting."""
    found = PHASES.search(line)
    return None if found is None else (float(found[1]), float(found[2]), float(found[3]))


def protocol(data_dir: str | None, baseline: str | None = None) -> None:
    """The table2 protocol through this install, and with ``baseline`` (another install's
    python) through that one too, in turn: the walls side by side on one machine."""
    interpreters = [("this install", sys.executable)]
    if baseline:
        interpreters.insert(0, ("baseline " + baseline, baseline))
    for label, python in interpreters:
        print(f"   {label}:")
        protocol_once(python, data_dir)


def protocol_once(python: str, data_dir: str | None) -> None:
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        args = [python, "-m", "uavbench.experiments.sweep", "experiment=table2",
                f"results_dir={tmp}", "progress=false", f"n_jobs={PROTOCOL_JOBS}"]
        if data_dir:
            args.append(f"data_dir={data_dir}")
        t0 = time.perf_counter()
        out = subprocess.run(args, cwd=tmp, check=True, capture_output=True, text=True).stdout
        wall = time.perf_counter() - t0
        runs = pd.read_parquet(Path(tmp) / "table2" / "runs.parquet")
    last = out.strip().splitlines()[-1]
    parent = last.rsplit("memory of this process", 1)[-1]
    phases = sweep_phases(last)
    workers = PROTOCOL_JOBS
    in_runs = runs["wall_time"].sum() / workers
    print(f"   table2 protocol ({len(runs)} runs: 8 algorithms x 4 scenarios x 50 seeds, N = 500,"
          f" T = 150): {wall:.1f} s wall on {os.cpu_count()} cores; peak resident memory of a "
          f"run's worker {runs['peak_rss_mb'].max():.0f} MB, of the sweep process{parent}")
    print(f"   of which inside the runs (sum of run wall times / {workers} workers): "
          f"{in_runs:.1f} s ({in_runs / wall:.0%}); planning, store, start-up and collecting: "
          f"{wall - in_runs:.1f} s")
    if phases is not None:
        planned, pooled, collected = phases
        print(f"   the sweep's phases: imports and Hydra {wall - sum(phases):.1f} s, planning "
              f"{planned:.1f} s, the pool {pooled:.1f} s ({pooled - in_runs:.1f} s beyond the "
              f"runs: the workers' start, storing, the last batch), collecting {collected:.1f} s")
    means = runs.groupby("algorithm")["wall_time"].mean().sort_values()
    print("   mean run wall time: " + ", ".join(f"{key} {1000 * t:.0f} ms"
                                                 for key, t in means.items()))


if __name__ == "__main__":
    main()
