# ACVDEPSO [47] (reconstructed: no full text or code was available; docs/fidelity.md §H1-§H5):
# a PSO / DE hybrid with an adaptive Cauchy perturbation of the global best.
name: acvdepso
encoding: cartesian
params:
  population_size: 500        # N (§4.1)
  inertia: 1.0                # c0 ("all PSO variants", §4.1)
  inertia_damping: 0.98       # omega_damp
  cognitive: 1.5              # c1
  social: 1.5                 # c2
  velocity_fraction: 0.5      # alpha (docs/fidelity.md §F6)
  initial_velocity: uniform
  boundary: clip
  gbest_update: synchronous
  batching: exact             # (PSO's field; used by the asynchronous update only)
  de_scale: 0.5               # F of the DE/rand/1/bin move on the personal bests
  de_crossover: 0.9           # CR
  cauchy_scale: 0.1           # lambda_0: lambda_t = lambda_0 (1 - t / T)
  iterations: ${budget.iterations}  # T_m, the Cauchy schedule's horizon: the run's budget
  max_evaluations: ${budget.evaluations}  # T_m from the evaluations when iterations is null
