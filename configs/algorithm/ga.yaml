# GA [46], real-coded, Yarpiz YPEA101 defaults (algorithms/ga.py).
name: ga
encoding: cartesian
params:
  population_size: 500        # N (§4.1)
  crossover_fraction: 0.7     # pc: 2 round(pc N / 2) = 350 children
  extra_range: 0.4            # gamma of the blend crossover
  mutation_fraction: 0.3      # pm: round(pm N) = 150 mutants
  mutation_rate: 0.1          # mu: ceil(mu D) genes per mutant
  mutation_step: 0.1          # sigma as a fraction of each variable's range
  selection: roulette         # roulette | tournament | random (YPEA101 options)
  selection_pressure: 8.0     # beta of the roulette weights exp(-beta J / J_worst)
  tournament_size: 3
