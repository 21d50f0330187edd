# LL-PSO [24]: the level-based learning swarm optimizer with the dynamic level pool
# (Yang et al., IEEE TEVC 2018; algorithms/llso.py).
name: llso
encoding: cartesian
params:
  population_size: 500        # NP (= N of §4.1)
  level_pool: [4, 6, 8, 10, 20, 50]  # S, the level numbers NL to choose from
  phi: 0.4                    # weight of the second exemplar
  selection_pressure: 7.0     # p_k ~ exp(7 r_k)
  harmonised: false           # true: damped inertia w_t on the r1 v term (not the original)
  inertia: 1.0                # used only when harmonised
  inertia_damping: 0.98
