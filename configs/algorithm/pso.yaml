# Canonical inertia-weight PSO [16] with FWL-PSO's machinery (algorithms/pso.py).
name: pso
encoding: cartesian
params:
  population_size: 500        # N (Table 1)
  inertia: 1.0                # c0 (Table 1)
  inertia_damping: 0.98       # omega_damp (Table 1)
  cognitive: 1.5              # c1 (Table 1)
  social: 1.5                 # c2 (Table 1)
  velocity_fraction: 0.5      # alpha, V_U = alpha (X_U - X_L): unstated in the paper (docs/fidelity.md §F6)
  initial_velocity: uniform   # eq. (8); the SPSO code's lineage uses zero
  boundary: clip              # eq. (18); the SPSO code mirrors the velocity
  gbest_update: synchronous   # eqs. (15)-(19); the SPSO code is asynchronous
  batching: exact             # asynchronous only: one particle an ask, or speculative
