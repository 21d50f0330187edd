"""Tuned configurations, honestly evaluated: ``uavbench tune experiment=tune``.

Per (optimizer, scenario) of the grid, Optuna's TPE sampler (Bergstra et al. 2011, NeurIPS
"Algorithms for hyper-parameter optimization"; ``optuna.samplers.TPESampler``, seeded)
proposes ``tune.trials`` settings of the optimizer's ``tune.spaces.<optimizer>`` fields;
each trial is the mean final cost over the tuning seeds (``tune.seeds``: a count from 0, a
list or ``{start, stop}``), every run through the ordinary sweep and store (variant ``trialNNN``),
so a rerun of the same command proposes the same trials and finds their runs done. The
best trial's setting and the defaults are then run on the held-out seeds (``tune.heldout``:
a count from ``tune.heldout_start``, or a list; never seen by the tuner; variants
``heldout-tuned`` and ``heldout-default``).

Written to ``results/<experiment>/``: ``tuned_params.yaml`` (the tuned fields per optimizer
and scenario, with the tuning mean and the seconds each step took) and ``trials.csv``, beside
``runs.parquet`` (the held-out runs among them). The default vs tuned table on the held-out
seeds (mean, std, rank-sum p) is the analysis side's: ``uavbench report results/<experiment>``
draws it (the "Tuning" section, and its ``tuning.csv``) from those files; data flows
experiments -> results -> paper_figures, never back.

Why Optuna directly and not the Hydra Optuna sweeper: the sweeper runs with hydra-core
1.3.8 but pins optuna < 3 (2.10), one sweeper multirun is one study with one fixed search
space, and the held-out evaluation needs a step after the study; a verb holds the three.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from pathlib import Path

import hydra
import numpy as np
import pandas as pd
import yaml
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig, OmegaConf

from uavbench.checks import check_known_fields, check_positive_int
from uavbench.experiments import store
from uavbench.experiments.grid import check_grid, effective_sweep, expand_seeds
from uavbench.experiments.hydra_app import launch, one_line_errors
from uavbench.experiments.sensitivity.space import Parameter, parse_space
from uavbench.experiments.sweep import plan, run_specs
from uavbench.paths import CONFIG_SEARCH_PATH

FIELDS = ("trials", "seeds", "heldout", "heldout_start", "sampler_seed", "startup_trials",
          "spaces")


def check_tune(section: Mapping, algorithms: Sequence[str]) -> dict:
    """The checked ``tune`` section: counts, disjoint seed sets, one space per optimizer."""
    check_known_fields("tune", section, FIELDS)
    settings = {"trials": 12, "seeds": 3, "heldout": 10, "heldout_start": 1000,
                "sampler_seed": 0, "startup_trials": 5, "spaces": {}, **section}
    check_positive_int("tune", "trials", settings["trials"], 1)
    check_positive_int("tune", "sampler_seed", settings["sampler_seed"], 0)
    check_positive_int("tune", "startup_trials", settings["startup_trials"], 1)
    check_positive_int("tune", "heldout_start", settings["heldout_start"], 0)
    settings["seeds"] = _seed_list(settings["seeds"], 0, "tune.seeds")
    settings["heldout"] = _seed_list(settings["heldout"], settings["heldout_start"],
                                     "tune.heldout")
    shared = sorted(set(settings["seeds"]) & set(settings["heldout"]))
    if shared:
        raise ValueError(f"tune.heldout: held-out seeds must be unseen by the tuner; "
                         f"{shared} are also in tune.seeds")
    spaces = settings["spaces"] or {}
    missing = [a for a in algorithms if a not in spaces]
    if missing:
        raise ValueError(f"tune.spaces: no space for {missing}; given: {sorted(spaces)}")
    settings["spaces"] = {a: parse_space(spaces[a], [a], f"tune.spaces.{a}")
                          for a in algorithms}
    return settings


def _seed_list(seeds: object, start: int, field: str) -> list[int]:
    """A count n (the seeds start .. start + n - 1), a list, or {start, stop}."""
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        check_positive_int(*field.split("."), seeds, 1)
        seeds = list(range(start, start + seeds))
    return expand_seeds(seeds, field)


def suggest(trial, space: Sequence[Parameter]) -> dict[str, int | float]:
    """One TPE proposal: integer, log-uniform or uniform per parameter."""
    values: dict[str, int | float] = {}
    for p in space:
        if p.scale == "integer":
            values[p.name] = trial.suggest_int(p.name, int(p.low), int(p.high))
        else:
            values[p.name] = trial.suggest_float(p.name, p.low, p.high, log=p.scale == "log")
    return values


def overrides_of(values: Mapping[str, int | float]) -> list[str]:
    return [f"algorithm.params.{name}={value!r}" for name, value in values.items()]


def cell_specs(cfg: DictConfig, overrides: list[str], algorithm: str, problem: str,
               variant: str, extra: list[str], seeds: list[int]) -> list[dict]:
    """The run specs of one variant of one cell, through the sweep's own ``plan``."""
    cell = OmegaConf.create(OmegaConf.to_container(cfg, resolve=False))
    cell.replace_sweep = {"variants": {variant: extra}, "seeds": seeds}
    return plan(cell, overrides, algorithms=[algorithm], problems=[problem])


def run_cell(specs: list[dict], n_jobs: int) -> list[float]:
    """Run (or find done) every spec; their final costs in spec order."""
    failures = run_specs(specs, n_jobs=n_jobs, progress=False)
    if failures:
        spec, error = failures[0]
        raise RuntimeError(f"tune: run {spec['algorithm']} {spec['problem']['name']} seed "
                           f"{spec['seed']} failed:\n{error}")
    return [float(store.read_summary(store.run_dir(Path(s["results_dir"]), s))["best_f"])
            for s in specs]


def tune_cell(cfg: DictConfig, overrides: list[str], settings: dict, algorithm: str,
              problem: str, n_jobs: int) -> tuple[dict, list[dict]]:
    """TPE on the tuning seeds, then default and tuned on the held-out seeds."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    space = settings["spaces"][algorithm]
    sampler = optuna.samplers.TPESampler(seed=settings["sampler_seed"],
                                         n_startup_trials=settings["startup_trials"])
    study = optuna.create_study(direction="minimize", sampler=sampler)
    trials: list[dict] = []
    started = time.perf_counter()
    for number in range(settings["trials"]):
        trial = study.ask()
        values = suggest(trial, space)
        specs = cell_specs(cfg, overrides, algorithm, problem, f"trial{number:03d}",
                           overrides_of(values), settings["seeds"])
        costs = run_cell(specs, n_jobs)
        mean = float(np.mean(costs)) if all(map(math.isfinite, costs)) else math.inf
        study.tell(trial, mean)
        trials.append({"algorithm": algorithm, "problem": problem, "trial": number,
                       "tuning_mean": mean, **values})
        print(f"[tune {algorithm}/{problem}] trial {number}: mean {mean:.6g} over "
              f"{len(costs)} seeds  {values}", flush=True)
    tuning_seconds = time.perf_counter() - started
    best = dict(study.best_trial.params)
    started = time.perf_counter()
    for variant, extra in (("heldout-default", []), ("heldout-tuned", overrides_of(best))):
        run_cell(cell_specs(cfg, overrides, algorithm, problem, variant, extra,
                            settings["heldout"]), n_jobs)
    record = {"params": best, "tuning_mean": float(study.best_value),
              "best_trial": int(study.best_trial.number),
              "tuning_seconds": round(tuning_seconds, 1),
              "heldout_seconds": round(time.perf_counter() - started, 1)}
    return record, trials


@hydra.main(version_base="1.3", config_path=CONFIG_SEARCH_PATH, config_name="config")
@one_line_errors("uavbench tune")
def _main(cfg: DictConfig) -> None:
    overrides = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    tune(cfg, overrides)


def tune(cfg: DictConfig, overrides: list[str]) -> dict:
    """Every cell of the grid tuned and evaluated; returns the tuned-params mapping."""
    if cfg.get("tune") is None:
        raise ValueError("tune: the config has no tune section (use experiment=tune)")
    sweep = effective_sweep(cfg)
    sweep["seeds"] = sweep.get("seeds") or [0]
    check_grid(sweep)
    settings = check_tune(OmegaConf.to_container(cfg.tune, resolve=True), sweep["algorithms"])
    # every held-out cell planned (and so checked) before any run
    for algorithm in sweep["algorithms"]:
        for problem in sweep["problems"]:
            cell_specs(cfg, overrides, algorithm, problem, "heldout-default", [],
                       settings["heldout"])
    tuned: dict[str, dict] = {}
    trials: list[dict] = []
    for algorithm in sweep["algorithms"]:
        for problem in sweep["problems"]:
            record, cell_trials = tune_cell(cfg, overrides, settings, algorithm, problem,
                                            int(cfg.n_jobs))
            tuned.setdefault(algorithm, {})[problem] = record
            trials.extend(cell_trials)
    experiment_dir = Path(cfg.results_dir) / cfg.experiment_name
    runs, _ = store.collect(experiment_dir)
    (experiment_dir / "tuned_params.yaml").write_text(yaml.safe_dump(tuned, sort_keys=False))
    pd.DataFrame(trials).to_csv(experiment_dir / "trials.csv", index=False)
    print(f"tuned params in {experiment_dir / 'tuned_params.yaml'}; {len(runs)} runs in "
          f"{experiment_dir}; default vs tuned on the held-out seeds: uavbench report "
          f"{experiment_dir}", flush=True)
    return tuned


def main(argv: Sequence[str] | None = None) -> None:
    launch(_main, argv, "uavbench tune")


if __name__ == "__main__":
    main()
