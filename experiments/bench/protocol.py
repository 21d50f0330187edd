"""Speed, side by side: ``uavbench bench [--data-dir DIR] [--protocol]``.

Prints, in one process and one session, with the machine and the package versions:

1. this suite's PSO on scenario 1 (N = 500, T = 150) against mealpy's OriginalPSO on the
   same objective and budget, one path per call as mealpy evaluates: wall-time ratio and
   the final costs of both;
2. the same against pyswarms' GlobalBestPSO with its swarm-at-once objective;
3. evaluations per second of every registered algorithm, and the share of the wall time
   spent in the cost (the rest is the optimizer's own overhead);
4. how the cost grows with the work: K waypoints, threats, swarm size;
5. peak resident memory of one run (a fresh process), and with ``--protocol`` the wall
   time and peak memory of the full ``table2`` protocol (8 x 4 x 50 runs) on this machine.

Timings are ratios against a baseline measured in the same process, never assertions.
The peers come from ``pip install -e ".[bench]"`` (mealpy pins numpy <= 1.26: use a
separate virtual environment for it).
"""

from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from importlib import metadata
from pathlib import Path

import numpy as np

from uavbench.algorithms import ALGORITHMS
from uavbench.checks import ArgumentParser
from uavbench.experiments.runner import Budget, run
from uavbench.experiments.seeding import run_rng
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
    parser.add_argument("--pool", action="store_true",
                        help="also time 384 short runs with n_jobs = 1 and 2")
    args = parser.parse_args(argv)
    problem, note = scenario_problem("s1", args.data_dir)
    print(machine())
    print(f"problem: {problem.name} {note}; N = 500, T = {args.iterations}\n")
    budget = Budget(iterations=args.iterations)
    ours = time_ours(problem, budget)
    if not args.skip_peers:
        peers(problem, budget, ours)
    registry(problem, budget, args.data_dir)
    scaling(problem, args.data_dir)
    memory(problem.name, args.data_dir)
    if args.pool:
        pool()
    if args.protocol:
        protocol(args.data_dir)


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


class _Timed:
    """Wraps a problem and adds up the time spent in ``evaluate`` (it has no row kernel)."""

    def __init__(self, problem):
        self.problem, self.name, self.seconds = problem, problem.name, 0.0
        self.dim, self.bounds = problem.dim, problem.bounds

    def evaluate(self, X):
        t0 = time.perf_counter()
        f = self.problem.evaluate(X)
        self.seconds += time.perf_counter() - t0
        return f


def registry(problem, budget: Budget, data_dir: str | None) -> None:
    print("3. every registered algorithm, one run each (after a 2-iteration warm-up run)")
    print(f"  {'algorithm':24s} {'wall s':>8s} {'evals':>8s} {'evals/s':>10s} "
          f"{'in cost':>8s} {'discarded':>10s} {'final cost':>12s}")
    for key, algorithm in ALGORITHMS.items():
        encoding = "spherical" if key == "spso" else "cartesian"
        target = problem if encoding == problem.encoding.name else \
            build_problem({**_fields(problem, data_dir), "encoding": encoding})
        rng = run_rng(0, key, problem.name)
        run(algorithm, algorithm.Params(), target, Budget(iterations=2), rng, max_redraws=1000)
        wrapped = _Timed(target)
        result, wall = timed(run, algorithm, algorithm.Params(), wrapped, budget,
                             run_rng(0, key, problem.name), 1000)
        print(f"  {algorithm.label:24s} {wall:8.3f} {result.evaluations:8d} "
              f"{result.evaluations / wall:10.0f} {wrapped.seconds / wall:8.0%} "
              f"{result.evaluations_discarded:10d} {result.best_f:12.2f}")
        if algorithm.sweep is not None and key == "spso":
            (compiled, compiled_wall), in_loop = _timed_sweeps(
                timed, run, algorithm, algorithm.Params(), target, budget,
                run_rng(0, key, problem.name), 1000, True)
            moves = _move_seconds(algorithm.Params(), target, compiled.iterations)
            same = compiled.best_f == result.best_f and \
                np.array_equal(compiled.best_x, result.best_x)
            print(f"  {algorithm.label + ' compiled loop':24s} {compiled_wall:8.3f} "
                  f"{compiled.evaluations:8d} {compiled.evaluations / compiled_wall:10.0f} "
                  f"{(in_loop - moves) / compiled_wall:7.0%}* "
                  f"{compiled.evaluations_discarded:10d} "
                  f"{compiled.best_f:12.2f}  x{wall / compiled_wall:.2f} faster, "
                  f"{'same' if same else 'DIFFERENT'} numbers")
    print("  in cost: share of the wall time inside the cost; the rest is the optimizer's"
          " own work.\n  discarded: rows moved speculatively and thrown away unseen by SPSO's"
          " asynchronous best and DE's in-place replacement (both exact).\n  compiled loop:"
          " run(..., row_kernels=True), the asynchronous best priced row by row through the"
          " problem's compiled cost (algorithms/pso_kernel.py); its cost and moves are one loop:"
          "\n  * its in-cost share is the loop's time less the same number of moves timed apart\n")


def _timed_sweeps(fn, *args):
    """fn(*args) and the seconds spent in ``pso_kernel.async_terrain_sweep`` meanwhile."""
    from uavbench.algorithms import pso_kernel

    original, spent = pso_kernel.async_terrain_sweep, [0.0]

    def sweep(*inputs):
        t0 = time.perf_counter()
        out = original(*inputs)
        spent[0] += time.perf_counter() - t0
        return out

    pso_kernel.async_terrain_sweep = sweep
    try:
        return fn(*args), spent[0]
    finally:
        pso_kernel.async_terrain_sweep = original


def _move_seconds(params, problem, iterations: int) -> float:
    """Seconds for ``iterations`` compiled moves (eqs. 15-18) of an N x D swarm alone."""
    from uavbench.algorithms.pso_kernel import move_kernel

    rng = np.random.default_rng(0)
    lower, upper = (np.asarray(b, dtype=np.float64) for b in problem.bounds)
    n, dim = params.population_size, lower.shape[0]
    X = lower + (upper - lower) * rng.random((n, dim))
    V, R1, R2 = np.zeros((n, dim)), rng.random((n, dim)), rng.random((n, dim))
    vmax, best = params.velocity_fraction * (upper - lower), X[0].copy()
    move = lambda: move_kernel(X, V, X, R1, R2, best, 0.9, params.cognitive,  # noqa: E731
                               params.social, vmax, lower, upper, params.boundary == "mirror")
    move()
    t0 = time.perf_counter()
    for _ in range(iterations):
        move()
    return time.perf_counter() - t0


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
    rows = [(n, evals_per_second(problem, n)) for n in (50, 500, 5000)]
    cells = [f"{n}: {rate:10.0f} paths/s" for n, rate in rows]
    print("  swarm size (evaluate, random paths) " + "  ".join(cells))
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


def protocol(data_dir: str | None) -> None:
    import pandas as pd

    with tempfile.TemporaryDirectory() as tmp:
        args = [sys.executable, "-m", "uavbench.experiments.sweep", "experiment=table2",
                f"results_dir={tmp}", "progress=false", f"n_jobs={PROTOCOL_JOBS}"]
        if data_dir:
            args.append(f"data_dir={data_dir}")
        t0 = time.perf_counter()
        out = subprocess.run(args, cwd=ROOT, check=True, capture_output=True, text=True).stdout
        wall = time.perf_counter() - t0
        runs = pd.read_parquet(Path(tmp) / "table2" / "runs.parquet")
    parent = out.strip().splitlines()[-1].rsplit("memory of this process", 1)[-1]
    workers = PROTOCOL_JOBS
    in_runs = runs["wall_time"].sum() / workers
    print(f"   table2 protocol ({len(runs)} runs: 8 algorithms x 4 scenarios x 50 seeds, N = 500,"
          f" T = 150): {wall:.1f} s wall on {os.cpu_count()} cores; peak resident memory of a "
          f"run's worker {runs['peak_rss_mb'].max():.0f} MB, of the sweep process{parent}")
    print(f"   of which inside the runs (sum of run wall times / {workers} workers): "
          f"{in_runs:.1f} s ({in_runs / wall:.0%}); planning, store, start-up and collecting: "
          f"{wall - in_runs:.1f} s")
    means = runs.groupby("algorithm")["wall_time"].mean().sort_values()
    print("   mean run wall time: " + ", ".join(f"{key} {1000 * t:.0f} ms"
                                                 for key, t in means.items()))


if __name__ == "__main__":
    main()
