"""A whole experiment on this machine: ``python -m experiments.sweep experiment=table2``.

The grid (algorithms x problems x variants x seeds) comes from the experiment config's
``sweep`` section. Every run is one task in one joblib pool (``n_jobs`` workers) with a
progress bar and an ETA; runs already in the store are skipped, so a stopped sweep resumes
where it stopped. A failed run is reported at the end and does not stop the others. The
finished runs are then gathered into ``runs.parquet`` and ``curves.parquet``.

Why not one Hydra multirun job per run: Hydra launches thousands of jobs slowly and stops
at the first failed batch. Hydra multirun is kept for clusters, one job per cell:
``python -m experiments.run -m experiment=table2 hydra/launcher=submitit_slurm``.
"""

from __future__ import annotations

import sys
import traceback
from pathlib import Path

import hydra
from hydra import compose
from hydra.core.hydra_config import HydraConfig
from joblib import Parallel, delayed
from omegaconf import DictConfig, OmegaConf
from tqdm import tqdm

from experiments import store
from experiments.execute import execute, make_specs, peak_rss_mb
from experiments.grid import check_grid, expand_seeds


@hydra.main(version_base="1.3", config_path="../configs", config_name="config")
def main(cfg: DictConfig) -> None:
    overrides = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    specs = plan(cfg, overrides)
    failures = run_specs(specs, n_jobs=int(cfg.n_jobs), progress=bool(cfg.progress))
    experiment_dir = Path(cfg.results_dir) / cfg.experiment_name
    runs, _ = store.collect(experiment_dir)
    print(f"{len(runs)} runs in {experiment_dir} (runs.parquet, curves.parquet); peak resident "
          f"memory of this process {peak_rss_mb():.0f} MB", flush=True)
    if failures:
        for spec, error in failures:
            print(f"FAILED {spec['algorithm']} {spec['problem']['name']} seed {spec['seed']}:\n"
                  f"{error}", file=sys.stderr)
        sys.exit(1)


def plan(cfg: DictConfig, overrides: list[str]) -> list[dict]:
    """Every run spec of the experiment, checked before any run starts."""
    sweep = OmegaConf.to_container(cfg.sweep, resolve=True)
    check_grid(sweep)
    seeds = expand_seeds(sweep["seeds"])
    kept = [o for o in overrides if o.split("=", 1)[0].lstrip("+~") not in ("algorithm", "problem")]
    per_algorithm = sweep.get("algorithm_overrides") or {}
    specs = []
    for variant, extra in (sweep.get("variants") or {"default": []}).items():
        for algorithm in sweep["algorithms"]:
            for problem in sweep["problems"]:
                cell = compose("config", overrides=[
                    *kept, f"algorithm={algorithm}", f"problem={problem}",
                    f"variant='{variant}'", *per_algorithm.get(algorithm, []), *extra])
                specs.extend(make_specs(cell, seeds))
    return specs


def run_specs(specs: list[dict], n_jobs: int = 1,
              progress: bool = True) -> list[tuple[dict, str]]:
    """Execute specs (skipping finished ones) in a joblib pool; returns the failures."""
    todo = [s for s in specs if not store.is_done(store.run_dir(Path(s["results_dir"]), s))]
    skipped = len(specs) - len(todo)
    if skipped:
        print(f"{skipped} of {len(specs)} runs already done; {len(todo)} to run", flush=True)
    if not todo:
        return []
    tasks = (delayed(_safe_execute)(spec) for spec in todo)
    results = Parallel(n_jobs=n_jobs, return_as="generator_unordered")(tasks) if n_jobs != 1 \
        else map(lambda s: _safe_execute(s), todo)
    failures = []
    with tqdm(total=len(todo), unit="run", disable=not progress, mininterval=1.0,
              file=sys.stderr) as bar:
        for spec, error in results:
            if error:
                failures.append((spec, error))
            bar.update(1)
    return failures


def _safe_execute(spec: dict) -> tuple[dict, str | None]:
    try:
        execute(spec)
        return spec, None
    except Exception:  # report, and let the other runs go on
        return spec, traceback.format_exc()


if __name__ == "__main__":
    main()
