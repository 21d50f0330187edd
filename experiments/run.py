"""One run (or one sweep cell under Hydra multirun): ``python -m experiments.run``.

    python -m experiments.run problem=e1 algorithm=pso seed=0
    python -m experiments.run experiment=facade seed=0
    python -m experiments.run -m experiment=table2              # one Hydra job per cell
    python -m experiments.run -m experiment=table2 hydra/launcher=submitit_slurm

A single run writes its result directory (``experiments.store``) and prints one line. Under
``-m`` each Hydra job is one (algorithm, problem) cell and runs the experiment's
``sweep.seeds``, skipping runs already done.
"""

from __future__ import annotations

import hydra
from hydra.core.hydra_config import HydraConfig
from hydra.types import RunMode
from omegaconf import DictConfig

from experiments.execute import execute, make_specs
from experiments.grid import expand_seeds


@hydra.main(version_base="1.3", config_path="../configs", config_name="config")
def main(cfg: DictConfig) -> None:
    multirun = HydraConfig.initialized() and HydraConfig.get().mode == RunMode.MULTIRUN
    seeds = expand_seeds(cfg.sweep.seeds) if multirun and cfg.sweep.seeds else None
    for spec in make_specs(cfg, seeds):
        row, cached = execute(spec)
        print(summary_line(row, cached), flush=True)


def summary_line(row: dict, cached: bool) -> str:
    where = "cached" if cached else f"{row.get('wall_time', float('nan')):.2f} s"
    return (f"{row['algorithm']} on {row['problem']} seed {row['seed']}: best {row['best_f']:.6g} "
            f"after {row.get('evaluations', '?')} evaluations, {row.get('iterations', '?')} "
            f"iterations ({where}) [{row['run_key']}]")


if __name__ == "__main__":
    main()
