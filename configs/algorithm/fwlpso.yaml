# FWL-PSO, Nguyen, Kwok & Ha 2024 (algorithms/fwlpso.py).
name: fwlpso
encoding: cartesian
params:
  population_size: 500        # N (Table 1)
  inertia: 1.0                # c0 (Table 1)
  inertia_damping: 0.98       # omega_damp (Table 1)
  cognitive: 1.5              # c1 (Table 1)
  social: 1.5                 # c2 (Table 1)
  velocity_fraction: 0.5      # alpha: unstated in the paper (docs/fidelity.md §F6)
  initial_velocity: uniform   # eq. (8)
  boundary: clip              # eq. (18)
  gbest_update: synchronous   # eqs. (15)-(19); F is refreshed once per iteration
  batching: exact             # (PSO's field; used by the asynchronous update only)
  elite_count: 25             # p (Table 1)
  weiszfeld_iterations: 25    # N_f (Table 1)
  weiszfeld_start: centroid   # F_1, "any point" (§2.2 iii): centroid | previous
  elite_pool: all             # eq. (11c) literally; "finite" drops inf elites
