# The one top-level config. Groups mirror the code: algorithm/ (algorithms/), problem/
# (problems/), game/ (the façade solver), experiment/ (sweeps over them).
# Precedence, lowest first: this file's values, the groups, the experiment, the command line.
# A problem family may carry its own protocol (the generated suite's instances set budget,
# initialisation and protocol: 20,000 evaluations, no redraws); an experiment or the command
# line replaces it key by key.
defaults:
  - _self_
  - algorithm: fwlpso
  - problem: e1
  - game: default
  - experiment: null
  - override hydra/job_logging: disabled
  - override hydra/hydra_logging: disabled

experiment_name: single      # results go to ${results_dir}/${experiment_name}/
variant: default             # a sweep variant's name (sensitivity values, ...)
seed: 0                      # one run's seed (experiments.run without -m)
budget:
  iterations: 150            # T_m (Table 1)
  evaluations: null          # or a function-evaluation budget (equal_fe)
  seconds: null              # or a wall limit per run: it ends with its best so far
initialisation:
  max_redraws: 1000          # redraw the initial population until one cost is finite (0: eq. 7 once)
protocol: default            # whose budget and initialisation these are (a problem family's: suite)
data_dir: null               # DEM directory; else $UAVBENCH_DATA_DIR, else ~/.cache/uavbench/dem
results_dir: results
n_jobs: 2                    # experiments.sweep workers (-1: every core)
fused: auto                  # fused loops (same numbers): auto where the runs repay the compile; always; never
progress: true
dry_run: false              # sweep, run -m: list the planned grid and its size, run nothing

sweep:                       # the grid of experiments.sweep and of `experiments.run -m` cells
  algorithms: [fwlpso]
  problems: [e1]
  seeds: null               # a list, or {start: 0, stop: 50}
  variants: null             # name -> extra overrides (sensitivity values, ...); null: one "default"
  algorithm_overrides: {}     # algorithm -> extra overrides (schedule horizons, ...)
replace_sweep: {}            # set by the CLI: sweep.<field>=... replaces the experiment's value
cell:                        # one job of `uavbench run -m`: a cell of the planned grid
  plan: null                 # the plan's directory (written by run -m before it launches)
  index: null                # the cell's number in it (run -m sweeps it over every cell)

hydra:
  callbacks:                 # a multirun ends with runs.parquet and curves.parquet, as a sweep
    collect:
      _target_: uavbench.experiments.collect.CollectOnMultirunEnd
  output_subdir: null
  run:
    dir: .
  sweep:
    dir: ${results_dir}/hydra-multirun/${experiment_name}
    subdir: ${hydra.job.num}
