# SPSO [22], Phung & Ha 2021 (algorithms/spso.py): PSO on spherical segment vectors.
name: spso
encoding: spherical
params:
  population_size: 500        # N (Table 1; SPSO_MAIN.m)
  inertia: 1.0                # w (SPSO_MAIN.m)
  inertia_damping: 0.98       # wdamp (SPSO_MAIN.m)
  cognitive: 1.5              # c1
  social: 1.5                 # c2
  velocity_fraction: 0.5      # alpha (SPSO_MAIN.m)
  initial_velocity: zero      # SPSO_MAIN.m
  boundary: mirror            # SPSO_MAIN.m
  gbest_update: asynchronous  # SPSO_MAIN.m: the global best updated after every particle
  batching: exact             # each particle asked alone (terrain: one fused loop); speculative
