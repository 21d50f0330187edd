# TPCSO [26] (reconstructed: the full text was not available; docs/fidelity.md §T1-§T6).
# The CSO base (Cheng & Jin 2015) is exact; the three phase rules are rebuilt from the abstract.
name: tpcso
encoding: cartesian
params:
  population_size: 500        # N (§4.1)
  phi: 0.1                    # social factor (PlatEMO CSO default; phi = 0 collapses the phases)
  iterations: ${budget.iterations}  # T_m, the phase schedule's horizon: the run's budget
  max_evaluations: ${budget.evaluations}  # T_m from the evaluations when iterations is null
  tau1: 0.3333333333333333    # phase 1 -> 2 at t / T = 1/3 (assumed)
  tau2: 0.6666666666666666    # phase 2 -> 3 at t / T = 2/3 (assumed)
  phase2_exemplar: mean_of_bests  # mean_of_bests | other_best | top_q_mean
  top_q: 5                    # q for top_q_mean
  split: fixed                # fixed halves ("co-evolutionary") | resplit every generation
  harmonised: false           # true: damped inertia on the r1 v term
  inertia: 1.0
  inertia_damping: 0.98
