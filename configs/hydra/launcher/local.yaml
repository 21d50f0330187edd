# This machine: Hydra's joblib launcher, one process per core.
defaults:
  - joblib

n_jobs: 2
