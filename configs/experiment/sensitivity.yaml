# @package _global_
# FWL-PSO's parameter sensitivity: one field varied at a time around Table 1's values.
defaults:
  - override /hydra/launcher: local

experiment_name: sensitivity
budget:
  iterations: 150
  evaluations: null
sweep:
  algorithms: [fwlpso]
  problems: [s1, s2]
  seeds: {start: 0, stop: 50}
  variants:
    default: []
    p=5: [algorithm.params.elite_count=5]
    p=10: [algorithm.params.elite_count=10]
    p=50: [algorithm.params.elite_count=50]
    p=100: [algorithm.params.elite_count=100]
    N_f=1: [algorithm.params.weiszfeld_iterations=1]
    N_f=5: [algorithm.params.weiszfeld_iterations=5]
    N_f=50: [algorithm.params.weiszfeld_iterations=50]
    alpha=0.1: [algorithm.params.velocity_fraction=0.1]
    alpha=0.2: [algorithm.params.velocity_fraction=0.2]
    c1=1.0: [algorithm.params.cognitive=1.0]
    c1=2.0: [algorithm.params.cognitive=2.0]
    c2=1.0: [algorithm.params.social=1.0]
    c2=2.0: [algorithm.params.social=2.0]
