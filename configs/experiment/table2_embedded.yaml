# @package _global_
# The §4.1 protocol on the embedded DEM (scenarios E1-E4; no download): the README's main job.
defaults:
  - override /hydra/launcher: local

experiment_name: table2_embedded
budget:
  iterations: 150
  evaluations: null
sweep:
  algorithms: [de, ga, pso, spso, llso, tpcso, acvdepso, fwlpso]
  problems: [e1, e2, e3, e4]
  seeds: {start: 0, stop: 10}
  variants:
    default: []                                  # each algorithm's own encoding (Cartesian; SPSO spherical)
    spherical: [algorithm.encoding=spherical]    # every algorithm on SPSO's spherical encoding

hydra:
  sweeper:
    params:
      algorithm: de,ga,pso,spso,llso,tpcso,acvdepso,fwlpso
      problem: e1,e2,e3,e4
