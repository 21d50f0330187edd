"""FWL-PSO: Fermat-Weber location particle swarm optimization.

L. V. Nguyen, N. M. Kwok, Q. P. Ha, "Fermat-Weber location particle swarm optimization for
cooperative path planning of unmanned aerial vehicles", Applied Soft Computing (2024) 112269.

The canonical PSO machinery of ``algorithms/pso.py`` (eqs. 7-10, 15-19) with one change:
the social attractor of eq. (15) is the Fermat-Weber location F of the p best personal
bests (eqs. 11, 13-14), recomputed once per iteration (synchronous, docs/fidelity.md §F12). The
reported solution is the best elite X_G = X_p^e(1, :) (Algorithm 1, line 15); F itself is
never evaluated (docs/fidelity.md §F4).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from uavbench.algorithms import pso
from uavbench.algorithms.base import Algorithm, evolve, stable_order
from uavbench.algorithms.fermat_weber import euclidean_norm, geometric_median
from uavbench.checks import check_choice, check_positive_int


@dataclass(frozen=True)
class Params(pso.Params):
    elite_count: int = 25                 # p = 0.05 N (Table 1)
    weiszfeld_iterations: int = 25        # N_f (Table 1)
    weiszfeld_start: str = "centroid"     # F_1 "any point" (§2.2 iii): centroid | previous
    elite_pool: str = "all"               # eq. (11c) literally; "finite": drop inf elites

    def __post_init__(self) -> None:
        super().__post_init__()
        check_positive_int("fwlpso", "elite_count", self.elite_count, 1)
        if self.elite_count > self.population_size:
            raise ValueError(f"fwlpso.elite_count: must be <= population_size "
                             f"({self.population_size}), got {self.elite_count}")
        check_positive_int("fwlpso", "weiszfeld_iterations", self.weiszfeld_iterations, 0)
        check_choice("fwlpso", "weiszfeld_start", self.weiszfeld_start,
                     ("centroid", "previous"))
        check_choice("fwlpso", "elite_pool", self.elite_pool, ("all", "finite"))
        check_choice("fwlpso", "gbest_update", self.gbest_update, ("synchronous",))


State = pso.State
init = pso.init
ask = pso.ask


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    previous = state.attractor if state.initialised else None
    state = pso.tell(params, state, X, fitness)
    if not state.initialised:
        return state
    return evolve(state, attractor=fermat_weber_attractor(params, state, previous))


def fermat_weber_attractor(params: Params, state: State,
                           previous: np.ndarray | None) -> np.ndarray:
    """Eqs. (11) and (13)-(14): the elite pool by a stable sort, then its Fermat-Weber
    location F (``geometric_median``)."""
    # elite pool: the p best personal bests by a stable ascending sort, eq. (11)
    order = stable_order(state.Jp)[: params.elite_count]
    if params.elite_pool == "finite" and np.isfinite(state.Jp[order[0]]):
        order = order[np.isfinite(state.Jp[order])]
    elites = state.Xp[order]
    # Weiszfeld start F_1 (§2.2 iii: "any point within a feasible domain")
    # (never an elite: eq. 14 makes every elite a fixed point, docs/fidelity.md §F1)
    start = previous if params.weiszfeld_start == "previous" else None
    return geometric_median(elites, None, params.weiszfeld_iterations, start, _tolerance(state))


def _tolerance(state: State) -> float:
    # eq. (14)'s coincidence test: 1e-12 times the box's diagonal (docs/fidelity.md §F2)
    return 1e-12 * euclidean_norm(state.upper - state.lower)


ALGORITHM = Algorithm(name="fwlpso", label="FWL-PSO", Params=Params, init=init, ask=ask,
                      tell=tell)
