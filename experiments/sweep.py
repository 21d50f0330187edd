"""A whole experiment on this machine: ``uavbench sweep experiment=table2``.

The grid (algorithms x problems x variants x seeds) comes from the experiment config's
``sweep`` section. Every run is one task in one pool of ``n_jobs`` workers (forked from
this process on Linux where it can fork, else joblib's) with a progress bar and an ETA;
runs already in the store are skipped, so a stopped sweep resumes where it stopped. A
failed run is reported at the end and does not stop the others. The finished runs are then
gathered into ``runs.parquet`` and ``curves.parquet``.
``dry_run=true`` lists the planned grid and its size without running anything.
An experiment with a ``sensitivity:`` section gets its variants from its sample design, one
per point (``uavbench.experiments.sensitivity.variants``).

Overrides of the grid replace the experiment's values (``sweep.seeds=[0, 1]``,
``sweep.variants={default: []}``; see ``uavbench.experiments.hydra_app``).

Why not one Hydra multirun job per run: Hydra launches thousands of jobs slowly and stops
at the first failed batch. Hydra multirun is kept for clusters, one job per cell:
``uavbench run -m experiment=table2 hydra/launcher=slurm``.
"""

from __future__ import annotations

import ctypes
import gc
import multiprocessing
import os
import signal
import sys
import threading
import time
import traceback
from collections import Counter
from collections.abc import Iterator, Sequence
from concurrent.futures import Future, ProcessPoolExecutor, as_completed
from concurrent.futures.process import BrokenProcessPool
from multiprocessing.connection import Connection
from multiprocessing.connection import wait as connection_wait
from pathlib import Path

import hydra
from hydra.core.hydra_config import HydraConfig
from joblib import Parallel, delayed
from omegaconf import DictConfig
from tqdm import tqdm

from uavbench.algorithms import plugins
from uavbench.algorithms.plugins import register_configs
from uavbench.checks import check_bool, check_choice, check_n_jobs
from uavbench.experiments import cells, store, warmup
from uavbench.experiments.grid import check_grid, effective_sweep, expand_seeds, narrow
from uavbench.experiments.hydra_app import launch, one_line_errors, register_suite_configs
from uavbench.experiments.sensitivity import variants as sensitivity_variants
from uavbench.experiments.sensitivity.design import record as design_record
from uavbench.experiments.sensitivity.design import write_design as write_design_file
from uavbench.experiments.specs import execute, make_specs, peak_rss_mb
from uavbench.paths import CONFIG_SEARCH_PATH
from uavbench.problems import register_configs as register_problem_configs
from uavbench.problems.terrain.suite import is_instance, retarget


@hydra.main(version_base="1.3", config_path=CONFIG_SEARCH_PATH, config_name="config")
@one_line_errors("uavbench sweep")
def _main(cfg: DictConfig) -> None:
    overrides = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    t0 = time.perf_counter()
    for flag in FLAGS:  # dry_run=maybe is not a yes
        check_bool("config", flag, cfg.get(flag, False))
    notes: list[str] = []
    specs = plan(cfg, overrides, notes=notes)
    if cfg.get("dry_run"):
        print(describe(specs, notes))
        return
    for line in notes:
        print(line, flush=True)
    n_jobs = check_n_jobs(cfg.n_jobs)
    check_choice("config", "fused", cfg.get("fused", "auto"), warmup.FUSE_MODES)
    experiment_dir = Path(cfg.results_dir) / cfg.experiment_name
    store.check_writable(experiment_dir)
    write_design(cfg, specs, overrides)
    store.clean_temporaries(experiment_dir / "runs")
    t1 = time.perf_counter()
    failures = run_specs(specs, n_jobs=n_jobs, progress=bool(cfg.progress),
                         fused=str(cfg.get("fused", "auto")))
    t2 = time.perf_counter()
    runs, _ = store.collect(experiment_dir)
    t3 = time.perf_counter()
    print(f"{len(runs)} runs in {experiment_dir} (runs.parquet, curves.parquet): planned in "
          f"{t1 - t0:.1f} s, run in {t2 - t1:.1f} s, collected in {t3 - t2:.1f} s; peak "
          f"resident memory of this process {peak_rss_mb():.0f} MB", flush=True)
    if failures:
        for spec, error in failures:
            print(f"FAILED {spec['algorithm']} {spec['problem']['name']} seed {spec['seed']}:\n"
                  f"{error}", file=sys.stderr)
        sys.exit(1)


FLAGS = ("dry_run", "progress", "force")  # true or false, nothing else


def plan(cfg: DictConfig, overrides: list[str], algorithms: Sequence[str] | None = None,
         problems: Sequence[str] | None = None, notes: list[str] | None = None) -> list[dict]:
    """Every run spec of the experiment (or of the named cells), checked before any run.

    Lines worth telling the user (overrides dropped by a narrowed grid) are appended to
    ``notes``. Nothing is written: a sensitivity design is written by ``write_design``
    when the sweep runs."""
    sweep = effective_sweep(cfg, notes)
    if sweep.get("seeds") is None:
        sweep["seeds"] = [int(cfg.seed)]
    if algorithms is not None:  # one cell's algorithm: the others' overrides are not its own
        sweep = narrow(sweep, list(algorithms), sweep.get("algorithms"))
    if problems is not None:
        sweep["problems"] = list(problems)
    check_grid(sweep)
    if cfg.get("sensitivity") is not None:  # a sample design: its points are the variants
        sweep["variants"] = sensitivity_variants(cfg, sweep["algorithms"], overrides)
    register_configs(sweep["algorithms"])  # nodes for names without a yaml (plugins)
    register_problem_configs(sweep["problems"])  # and for plug-in problem kinds
    check_plugins(sweep["algorithms"])
    if any(is_instance(str(p)) for p in sweep["problems"]):
        register_suite_configs()  # nodes problem/<name> of the generated suite
    cells.clear()  # group choices composed afresh (nodes may have been stored since)
    kept = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") not in ("algorithm", "problem")]
    rows = [(variant, extra, algorithm)
            for variant, extra in (sweep.get("variants") or {"default": []}).items()
            for algorithm in sweep["algorithms"]]
    _ROWS[:] = [(kept, variant, extra, algorithm, sweep, expand_seeds(sweep["seeds"]))
                for variant, extra, algorithm in rows]
    try:
        return [spec for row in _plan_rows(len(rows), cfg.get("n_jobs", 1)) for spec in row]
    finally:
        _ROWS.clear()


_CHECKED: set[str] = set()  # plug-ins checked for reproducibility in this process


def check_plugins(algorithms: Sequence[str]) -> None:
    """The first time this process plans a plug-in optimizer (any name that is not a
    built-in), ``plugins.check_reproducible`` runs it twice on a small problem; a
    ValueError (another result under the same key) refuses the sweep in one line."""
    check = getattr(plugins, "check_reproducible", None)
    for name in algorithms:
        if check is None or name in plugins.builtins() or name in _CHECKED:
            continue
        check(name)
        _CHECKED.add(name)


def write_design(cfg: DictConfig, specs: Sequence[dict], overrides: Sequence[str]) -> None:
    """A sensitivity sweep's ``design.json`` beside its runs, written when the sweep runs
    (never by a dry run or a refused sweep: a finished experiment's design stays)."""
    if cfg.get("sensitivity") is None or not specs:
        return
    algorithms = list(dict.fromkeys(spec["algorithm"] for spec in specs))
    experiment_dir = Path(specs[0]["results_dir"]) / specs[0]["experiment"]
    write_design_file(experiment_dir, design_record(cfg, algorithms, overrides))


_ROWS: list[tuple] = []  # plan's (variant, algorithm) rows, read by forked planners


def can_fork() -> bool:
    """Whether planners may be forked: the OS forks, and this process runs one thread (a
    fork copies no other thread, so a lock one of them held would stay locked)."""
    return "fork" in multiprocessing.get_all_start_methods() and threading.active_count() == 1


def _plan_row(index: int) -> list[dict]:
    """The specs of one (variant, algorithm) row of the grid: a composed config per problem
    (``cells.compose_cell``: the variants of a row share their group choices' compose)."""
    kept, variant, extra, algorithm, sweep, seeds = _ROWS[index]
    per_algorithm = sweep.get("algorithm_overrides") or {}
    specs, suite_cell = [], None  # one composed suite instance serves the others (retarget)
    for problem in sweep["problems"]:
        if suite_cell is not None and is_instance(problem):
            cell = retarget(suite_cell, problem)
        else:
            cell = cells.compose_cell([
                *kept, f"algorithm={algorithm}", f"problem={problem}", f"variant='{variant}'",
                *per_algorithm.get(algorithm, []), *extra])
            suite_cell = cell if is_instance(problem) else suite_cell
        specs.extend(make_specs(cell, seeds))
    return specs


def _plan_rows(count: int, n_jobs: object) -> list[list[dict]]:
    """Every row's specs, in order: composed by ``n_jobs`` forked processes where this process
    can fork (Hydra's compose takes 0.1-0.17 s), else here. A row that fails in a forked
    planner is planned again here, so its error is raised as the serial planner raises it."""
    try:
        jobs = check_n_jobs(n_jobs)
    except ValueError:  # refused with its one line when the sweep starts its pool
        jobs = 1
    workers = min(count, (os.cpu_count() or 1) if jobs == -1 else jobs)
    if workers < 2 or not can_fork():
        return [_plan_row(i) for i in range(count)]
    try:
        # the planners end with this process, however it ends (kill -9 included)
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork"),
                                 initializer=end_with_parent,
                                 initargs=(os.getpid(),)) as pool:
            planned: dict[int, list[dict]] = {}
            tasks = planner_tasks([row[3] for row in _ROWS[:count]], workers)
            for indices, rows in zip(tasks, pool.map(_plan_task, tasks), strict=True):
                planned.update(zip(indices, rows, strict=True))
            return [planned[i] for i in range(count)]
    except Exception:  # noqa: BLE001 - the serial planner raises the real error, unchanged
        return [_plan_row(i) for i in range(count)]


def planner_tasks(algorithms: list[str], workers: int) -> list[list[int]]:
    """The rows (their indices) each forked planner takes at a time: an algorithm's rows
    together, so that its variants share their cells' compose (``cells.compose_cell``); the
    largest split in two while there are fewer tasks than ``workers``."""
    tasks: dict[str, list[int]] = {}
    for index, algorithm in enumerate(algorithms):
        tasks.setdefault(algorithm, []).append(index)
    found = list(tasks.values())
    while len(found) < workers and max(len(t) for t in found) > 1:
        largest = max(found, key=len)
        found.remove(largest)
        found += [largest[:len(largest) // 2], largest[len(largest) // 2:]]
    return sorted(found)


def _plan_task(indices: list[int]) -> list[list[dict]]:
    return [_plan_row(i) for i in indices]


def describe(specs: list[dict], notes: Sequence[str] = ()) -> str:
    """The planned grid, one line per (variant, algorithm, problem) cell, its size, and the
    plan's ``notes`` (overrides a narrowed grid dropped)."""
    cells = Counter((s["variant"], s["algorithm"], s["problem"]["name"]) for s in specs)
    done = sum(store.is_done(store.run_dir(Path(s["results_dir"]), s)) for s in specs)
    lines = [f"{variant:>16}  {algorithm:>10}  {problem:>10}  {count} seeds"
             for (variant, algorithm, problem), count in cells.items()]
    lines += list(notes)
    lines.append(f"{len(specs)} runs in {len(cells)} cells ({done} already done); dry run, "
                 f"nothing was run")
    return "\n".join(lines)


def run_specs(specs: list[dict], n_jobs: int = 1, progress: bool = True,
              fused: str = "auto") -> list[tuple[dict, str]]:
    """Execute specs (skipping finished ones) in a pool of ``n_jobs`` workers (forked on
    Linux where this process can fork, else joblib's); returns the failures.

    Before the pool starts, the kernels the runs to do use are compiled here, with one line
    first when numba's cache is cold (``warmup``), so the bar's ETA counts runs only; with
    ``fused="auto"`` only the fused loops whose runs repay their compile (``warmup.plan_fused``:
    the others run their generic loop, the same numbers, and a line says which). A run
    directory that holds another run (copied or linked under this run's name) is recomputed,
    with one warning line. Under a wall limit (``budget.seconds``) a run whose worker is
    still busy ``GRACE_S`` seconds past it is ended with its worker (``bounded_results``)
    and reported as failed; the other runs go on."""
    todo, copies = [], []
    for spec in specs:
        reason = None if spec.get("force") else store.verify(
            store.run_dir(Path(spec["results_dir"]), spec))
        if spec.get("force") or reason is not None:
            todo.append(spec)
        if reason is not None and store.COPIED in reason:
            copies.append(store.run_dir(Path(spec["results_dir"]), spec).name)
    todo, generic = warmup.plan_fused(todo, min(pool_workers(n_jobs), max(1, len(todo))),
                                      fused)
    cold = warmup.cold_optimizers(todo) if todo else []
    if cold:
        warmup.say(warmup.message(cold))
    if generic and fused == "auto":
        warmup.say(warmup.generic_message(
            generic, sum(spec.get("fused") is False for spec in todo)))
    if copies:
        print(f"warning: {len(copies)} run director{'y holds' if len(copies) == 1 else 'ies hold'}"
              f" another run ({store.COPIED}: its summary's run_key is not its name), "
              f"recomputed: {copies[0]}{' ...' if len(copies) > 1 else ''}", file=sys.stderr,
              flush=True)
    skipped = len(specs) - len(todo)
    if skipped:
        print(f"{skipped} of {len(specs)} runs already done; {len(todo)} to run", flush=True)
    if not todo:
        return []
    warmup.warm_up(todo)  # compiled here, before the bar: its ETA is the runs' alone
    os.environ[SWEEP_PID] = str(os.getpid())  # workers end with this process (end_with_parent)
    # runs in batches: joblib's automatic batching starts at one run per round trip, which
    # made a sweep of short runs slower with 2 workers than with 1 (bench: `--pool`)
    batch = pool_batch_size(len(todo), n_jobs)
    forks = sys.platform.startswith("linux") and can_fork()
    # forked on Linux only: macOS forks unsafely (its system frameworks; its default is spawn)
    if forks and any(run_limit(spec) is not None for spec in todo):
        results = bounded_results(todo, n_jobs)
    elif n_jobs == 1:
        results = map(_safe_execute, todo)
    elif forks:
        results = forked_results(todo, n_jobs, batch)
    else:
        results = Parallel(n_jobs=n_jobs, return_as="generator_unordered", batch_size=batch)(
            delayed(_safe_execute)(spec) for spec in todo)
    failures, claimed = [], 0
    with Progress(total=len(todo), unit="run", disable=not progress, mininterval=1.0,
              file=sys.stderr) as bar:
        for spec, error in results:
            if error == CLAIMED:
                claimed += 1
            elif error:
                failures.append((spec, error))
            bar.update(1)
    if claimed:
        print(f"{claimed} runs were being computed by another process (claimed); collect "
              f"again when it ends", flush=True)
    return failures


GRACE_S = 10.0  # seconds a run may go on past its budget.seconds before its worker is ended


def run_limit(spec: dict) -> float | None:
    """The wall time after which a run's worker is ended: ``budget.seconds`` (the runner
    stops the run there itself, between calls) plus ``GRACE_S``; None without a limit."""
    seconds = (spec.get("budget") or {}).get("seconds") if isinstance(spec, dict) else None
    return None if seconds is None else float(seconds) + GRACE_S


def bounded_results(todo: list[dict], n_jobs: int) -> Iterator[tuple[dict, str | None]]:
    """``_safe_execute`` of every spec, in the order they finish, by forked workers, one run
    at a time each; a worker busy with a run past its ``run_limit`` is killed, the run
    reported as failed (stopped), and a new worker forked for the runs left.

    The pool of ``forked_results`` cannot end one task (a call that never returns: a
    plug-in's ``ask`` that hangs in compiled code, which the runner's own limit cannot
    interrupt). A worker that dies otherwise stops the sweep as there."""
    context = multiprocessing.get_context("fork")
    parent = os.getpid()
    pending = list(range(len(todo)))[::-1]
    idle: list[tuple[Connection, multiprocessing.Process]] = []
    busy: dict[Connection, tuple[multiprocessing.Process, int, float | None]] = {}

    def start() -> tuple[Connection, multiprocessing.Process]:
        ours, theirs = context.Pipe()
        worker = context.Process(target=_bounded_worker, args=(theirs, todo, parent),
                                 daemon=True)
        worker.start()
        theirs.close()
        return ours, worker

    finished = 0
    try:
        idle += [start() for _ in range(min(pool_workers(n_jobs), len(todo)))]
        while pending or busy:
            while idle and pending:
                connection, worker = idle.pop()
                index = pending.pop()
                limit = run_limit(todo[index])
                connection.send(index)
                busy[connection] = (worker, index,
                                    None if limit is None else time.monotonic() + limit)
            deadlines = [d for _, _, d in busy.values() if d is not None]
            wait = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
            for connection in connection_wait(list(busy), wait):
                worker, index, _ = busy.pop(connection)
                try:
                    spec, error = connection.recv()
                except (EOFError, OSError):
                    raise RuntimeError(
                        f"a sweep worker died (killed by the system, out of memory?) after "
                        f"{finished} of {len(todo)} runs: the finished runs are stored; run "
                        f"the same command again to resume") from None
                finished += 1
                idle.append((connection, worker))
                yield spec, error
            now = time.monotonic()
            for connection, (worker, index, deadline) in list(busy.items()):
                if deadline is None or now < deadline:
                    continue
                del busy[connection]
                _kill(worker, connection)
                finished += 1
                seconds = todo[index]["budget"]["seconds"]
                yield todo[index], (
                    f"stopped: still running {GRACE_S:g} s past its budget.seconds = "
                    f"{seconds}, its worker was ended (a call that does not return: the "
                    f"optimizer's init, ask or tell, or the problem's evaluate)")
                if pending:
                    idle.append(start())
    finally:
        for connection, worker in [*idle, *((c, w) for c, (w, _, _) in busy.items())]:
            _kill(worker, connection)


def _bounded_worker(connection: Connection, todo: list[dict], parent: int) -> None:
    end_with_parent(parent)
    while True:
        try:
            index = connection.recv()
        except (EOFError, OSError):
            return
        connection.send(_safe_execute(todo[index]))


def _kill(worker: multiprocessing.Process, connection: Connection) -> None:
    connection.close()
    if worker.is_alive():
        worker.kill()
    worker.join(timeout=5)


class Progress(tqdm):
    """The sweep's progress bar, without tqdm's monitor thread: a bar starts it and it lives
    on, and a process with a second thread no longer forks its planners or its workers
    (``can_fork``). The bar is updated after every run; the monitor only refreshes bars
    that wait longer than ``maxinterval``."""

    monitor_interval = 0


CLAIMED = "claimed"
MAX_BATCH = 8  # runs per round trip to a worker: the tail imbalance stays one batch


def pool_workers(n_jobs: int) -> int:
    """The pool's size: ``n_jobs``, or for ``n_jobs < 0`` every core but ``-1 - n_jobs``
    (joblib's convention)."""
    return n_jobs if n_jobs > 0 else max(1, (os.cpu_count() or 1) + 1 + n_jobs)


def pool_batch_size(runs: int, n_jobs: int) -> int:
    """Runs sent to a worker at once: up to MAX_BATCH, and at least 4 batches per worker."""
    return max(1, min(MAX_BATCH, runs // (4 * pool_workers(n_jobs))))


def forked_results(todo: list[dict], n_jobs: int, batch: int) -> Iterator[tuple[dict, str | None]]:
    """``_safe_execute`` of every spec, in the order they finish, by workers forked from this
    process, ``batch`` specs a task.

    A forked worker starts with this process's imports, its loaded DEMs and its built
    problems: no interpreter to start and no modules to import again, about 1 s of each
    worker's start that joblib's fresh processes pay (bench ``--protocol``). If the sweep
    stops (an error, Ctrl-C, the consumer leaving), the workers are ended with it; runs
    already stored stay, and the same command resumes after them.
    """
    chunks = [todo[i:i + batch] for i in range(0, len(todo), batch)]
    pool = ProcessPoolExecutor(min(pool_workers(n_jobs), len(chunks)),
                               mp_context=multiprocessing.get_context("fork"))
    try:  # the workers are forked now, at the first submit, before any other thread starts
        futures = [pool.submit(_execute_batch, chunk) for chunk in chunks]
    except BaseException:
        _end_workers(pool)
        raise
    return _as_finished(pool, futures, len(todo))


def _as_finished(pool: ProcessPoolExecutor, futures: list[Future],
                 runs: int) -> Iterator[tuple[dict, str | None]]:
    finished = 0
    try:
        for future in as_completed(futures):
            try:
                results = future.result()
            except BrokenProcessPool:
                raise RuntimeError(
                    f"a sweep worker died (killed by the system, out of memory?) after "
                    f"{finished} of {runs} runs: the finished runs are stored; run the same "
                    f"command again to resume") from None
            finished += len(results)
            yield from results
    except BaseException:
        _end_workers(pool)
        raise
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _execute_batch(specs: list[dict]) -> list[tuple[dict, str | None]]:
    return [_safe_execute(spec) for spec in specs]


def _end_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate a pool's workers now (its queued batches are not run)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # before shutdown
    pool.shutdown(wait=False, cancel_futures=True)                        # forgets them
    for process in processes:
        if process.is_alive():
            process.terminate()
    for process in processes:
        process.join(timeout=5)


def _safe_execute(spec: dict) -> tuple[dict, str | None]:
    end_with_parent()
    try:
        row, _ = execute(spec)
        return spec, None if row is not None else CLAIMED
    except Exception:  # report, and let the other runs go on
        return spec, traceback.format_exc()
    finally:
        freeze_after_first_run()


_FROZEN: list[bool] = []


def freeze_after_first_run() -> None:
    """Once per process, after its first run: ``gc.freeze()`` the objects alive then.

    They are the imports, the loaded kernels and the caches, which live as long as the
    worker. Without it, every full collection of the cyclic garbage collector walks them
    all, about 90 ms a time: per worker and 160 table2 runs, 1.8-2.0 s in the collector,
    against 0.3-0.4 s frozen. Objects made later are collected as before.
    """
    if not _FROZEN:
        _FROZEN.append(True)
        gc.freeze()


_PARENT: list[int] = []
SWEEP_PID = "UAVBENCH_SWEEP_PID"   # the sweep's process id, inherited by its pool workers


def end_with_parent(parent: int | None = None) -> None:
    """In a pool worker or a planner, ask the kernel to end this process when the sweep's
    process (``parent``, default ``$UAVBENCH_SWEEP_PID``) dies.

    Linux's PR_SET_PDEATHSIG (prctl); elsewhere a no-op. Set once per process.
    """
    sweep = int(os.environ.get(SWEEP_PID, "0") or 0) if parent is None else parent
    if _PARENT or not sys.platform.startswith("linux") or sweep in (0, os.getpid()):
        return
    _PARENT.append(sweep)
    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG = 1
    except OSError:
        return
    if os.getppid() != _PARENT[0]:  # the parent died before the call took effect
        os._exit(1)


def main(argv: Sequence[str] | None = None) -> None:
    launch(_main, argv, "uavbench sweep",
           interrupted="the finished runs are stored, and the same command resumes after them")


if __name__ == "__main__":
    main()
