"""SPSO: spherical vector-based particle swarm optimization.

M. D. Phung, Q. P. Ha, "Safety-enhanced UAV path planning with spherical vector-based
particle swarm optimization", Applied Soft Computing 107 (2021) 107376 (the FWL-PSO paper's
baseline [22]); update rules from the authors' public MATLAB code (docs/fidelity.md §S1-§S7).

SPSO is the inertia PSO of ``algorithms/pso.py`` searching the spherical segment space
(magnitude r, elevation psi, azimuth phi per segment; ``problems.terrain.encoding``), with
the reference code's behaviours as defaults: zero initial velocity, velocity mirroring at
the bounds, the global best updated after every particle (asynchronous, exact).
SPSO_MAIN.m redraws the swarm until one particle is feasible: that is the runner's
``initialisation.max_redraws``, the same for every algorithm, its redraws counted.
The encoding is chosen by ``configs/algorithm/spso.yaml`` (``encoding: spherical``).
"""

from __future__ import annotations

from dataclasses import dataclass

from uavbench.algorithms import pso
from uavbench.algorithms.base import Algorithm


@dataclass(frozen=True)
class Params(pso.Params):
    initial_velocity: str = "zero"        # SPSO_MAIN.m: velocities start at 0
    boundary: str = "mirror"              # SPSO_MAIN.m: negate v where x left its range, then clip
    gbest_update: str = "asynchronous"    # SPSO_MAIN.m: GlobalBest updated inside the particle loop


State = pso.State
init = pso.init
ask = pso.ask
tell = pso.tell

ALGORITHM = Algorithm(name="spso", label="SPSO", Params=Params, init=init, ask=ask, tell=tell)
