"""One run, or one cell of an experiment's grid per Hydra job under multirun: ``uavbench run``.

    uavbench run problem=e1 algorithm=pso seed=0
    uavbench run problem=g1-smooth-sparse-k10-0            # the suite's protocol (see below)
    uavbench run problem=path/to/scenario.yaml             # a problem yaml outside the repository
    uavbench run experiment=facade seed=0
    uavbench run -m experiment=table2                     # one Hydra job per grid cell
    uavbench run -m experiment=table2 hydra/launcher=slurm
    uavbench run -m experiment=smoke hydra/launcher=submitit_local   # the SLURM path, locally

A single run writes its result directory (``uavbench.experiments.store``) and prints one
line, ending with the protocol it ran under: the defaults' (``configs/config.yaml``), a
problem family's (a suite instance carries the suite's: 20,000 evaluations, no initial
redraws), or the experiment's; a ``budget.*`` or ``initialisation.*`` override replaces that
key and is named on the line.

Under ``-m`` the grid is the experiment's ``sweep`` section, planned as the sweep plans it
(``uavbench.experiments.multirun``): each Hydra job is one (variant, algorithm, problem) cell
and runs its seeds, skipping runs already done; each line names its cell. When the multirun
ends, ``runs.parquet`` and ``curves.parquet`` are gathered as the sweep does (``uavbench
collect DIR`` does it by hand). ``uavbench run cell.plan=DIR cell.index=I`` runs one planned
cell again (a failed job).
"""

from __future__ import annotations

import sys
import traceback
from collections.abc import Sequence

import hydra
from hydra.core.hydra_config import HydraConfig
from omegaconf import DictConfig

from uavbench.checks import check_choice
from uavbench.experiments import warmup
from uavbench.experiments.hydra_app import launch, one_line_errors
from uavbench.experiments.multirun import expand, load_cell
from uavbench.experiments.specs import execute, make_specs
from uavbench.paths import CONFIG_SEARCH_PATH

PROTOCOL_KEYS = ("budget", "initialisation")  # what a protocol sets


@hydra.main(version_base="1.3", config_path=CONFIG_SEARCH_PATH, config_name="config")
@one_line_errors("uavbench run")
def _main(cfg: DictConfig) -> None:
    fused = str(cfg.get("fused", "auto"))
    check_choice("config", "fused", fused, warmup.FUSE_MODES)
    if cfg.get("cell") and cfg.cell.get("index") is not None:
        run_cell(load_cell(cfg.cell.plan, cfg.cell.index), fused)
        return
    task = list(HydraConfig.get().overrides.task) if HydraConfig.initialized() else []
    note = protocol_note(cfg, task)
    # a fused loop compiled only where these runs repay it (the same numbers either way)
    for spec in warmup.plan_fused(make_specs(cfg), 1, fused)[0]:
        row, cached = execute(spec)
        if row is None:
            print(f"{spec['algorithm']} on {spec['problem']['name']} seed {spec['seed']}: "
                  f"being computed by another process (claimed), skipped", flush=True)
            continue
        print(f"{summary_line(row, cached)}; {note}", flush=True)


def run_cell(specs: list[dict], fused: str = "auto") -> None:
    """Every run of one planned cell; a failed run does not stop the others, and the job
    fails at the end, naming how many failed (their tracebacks on stderr). ``fused``: as
    the sweep's option, for this cell's runs (``warmup.plan_fused``)."""
    failed = []
    for spec in warmup.plan_fused(specs, 1, fused)[0]:
        label = f"[{spec['algorithm']}/{spec['problem']['name']}/{spec['variant']}]"
        try:
            row, cached = execute(spec)
        except Exception:  # noqa: BLE001 - reported, and the cell's other runs go on
            print(f"FAILED {label} seed {spec['seed']}:\n{traceback.format_exc()}",
                  file=sys.stderr, flush=True)
            failed.append(spec["seed"])
            continue
        if row is None:
            print(f"{label} seed {spec['seed']}: being computed by another process "
                  f"(claimed), skipped", flush=True)
            continue
        print(summary_line(row, cached, cell=True), flush=True)
    if failed:
        raise RuntimeError(f"{len(failed)} of {len(specs)} runs failed in cell "
                           f"{label} (seeds {failed}); the others are stored")


def summary_line(row: dict, cached: bool, cell: bool = False) -> str:
    where = "cached" if cached else f"{row.get('wall_time', float('nan')):.2f} s"
    label = f"[{row['algorithm']}/{row['problem']}/{row.get('variant', 'default')}] " if cell \
        else ""
    return (f"{label}{row['algorithm']} on {row['problem']} seed {row['seed']}: best "
            f"{row['best_f']:.6g} after {row.get('evaluations', '?')} evaluations, "
            f"{row.get('iterations', '?')} iterations ({where}) [{row['run_key']}]")


def protocol_note(cfg: DictConfig, task: Sequence[str]) -> str:
    """Which protocol the run's budget and initialisation come from, and what they are:
    ``protocol suite: 20000 evaluations, no initial redraws``."""
    choices = HydraConfig.get().runtime.choices if HydraConfig.initialized() else {}
    source = f"experiment {cfg.experiment_name}" if choices.get("experiment") \
        else f"protocol {cfg.get('protocol') or 'default'}"
    mine = [o.lstrip("+~") for o in task if o.lstrip("+~").split("=")[0].split(".")[0]
            in PROTOCOL_KEYS]
    if mine:
        source += f" with {', '.join(mine)} from the command line"
    budget = cfg.budget
    limits = [f"{budget[k]} {k}" for k in ("iterations", "evaluations") if budget.get(k)]
    redraws = int(cfg.get("initialisation", {}).get("max_redraws") or 0)
    drawn = "no initial redraws" if redraws == 0 else f"up to {redraws} initial redraws"
    return f"{source}: {' or '.join(limits)}, {drawn}"


def main(argv: Sequence[str] | None = None) -> None:
    launch(_main, argv, "uavbench run", prepare=expand)


if __name__ == "__main__":
    main()
