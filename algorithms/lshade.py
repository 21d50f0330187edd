"""L-SHADE: success-history adaptive DE with linear population size reduction.

R. Tanabe, A. Fukunaga, "Improving the search performance of SHADE using linear
population size reduction", IEEE CEC 2014, on SHADE (Tanabe & Fukunaga, IEEE CEC 2013).
current-to-pbest/1/bin with an external archive; memories M_CR, M_F of H entries,
updated with the weighted Lehmer mean; the terminal value of M_CR; LPSR from N_init =
round(18 D) to N_min = 4 over the run; |A| = round(2.6 N); p = 0.11; the midpoint repair of
violated bounds. The shared machinery and the horizon rule are in ``algorithms/shade.py``.

Horizon: ``max_evaluations`` (MAX_NFE) when the budget is in evaluations; with an
iteration budget the schedule runs on generations / ``iterations``. Left None, both are the
run's budget (the runner fills them: ``experiments.runner.with_horizon``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavbench.algorithms import shade
from uavbench.algorithms.base import Algorithm, evolve
from uavbench.checks import check_positive_int, check_range

OWNER = "lshade"
MEMORY = {"averaged": False, "fixed_last": False}  # L-SHADE: M_k = mean_WL, every entry written


@dataclass(frozen=True)
class Params:
    population_size: int | None = None    # N_init; None: round(population_rate * D) (L-SHADE)
    population_rate: float = 18.0         # r^N_init = 18 (L-SHADE tuned value)
    min_population_size: int = 4          # N_min = 4 (L-SHADE)
    memory_size: int = 6                  # H = 6 (L-SHADE)
    archive_rate: float = 2.6             # r^arc: |A| = round(2.6 N) (L-SHADE)
    p_best: float = 0.11                  # p of current-to-pbest/1 (L-SHADE)
    memory_f_init: float = 0.5            # M_F entries at start (SHADE)
    memory_cr_init: float = 0.5           # M_CR entries at start (SHADE)
    iterations: int | None = None         # G_max horizon; None: the run's iteration budget
    max_evaluations: int | None = None    # MAX_NFE horizon; None: the run's evaluation budget

    def __post_init__(self) -> None:
        shade.check_population(OWNER, self.population_size, self.min_population_size)
        check_range(OWNER, "population_rate", self.population_rate, 0.0, 1000.0)
        check_positive_int(OWNER, "memory_size", self.memory_size, 1)
        check_range(OWNER, "archive_rate", self.archive_rate, 0.0, 100.0)
        check_range(OWNER, "p_best", self.p_best, 0.0, 1.0)
        check_range(OWNER, "memory_f_init", self.memory_f_init, 0.0, 1.0)
        check_range(OWNER, "memory_cr_init", self.memory_cr_init, 0.0, 1.0)
        shade.check_horizon(OWNER, self.iterations, self.max_evaluations)


State = shade.State


def initial_size(params: Params, dim: int) -> int:
    """N_init = round(r^N_init D) (L-SHADE), at least N_min; or the given population_size."""
    if params.population_size is not None:
        return params.population_size
    return max(params.min_population_size, shade.round_half_up(params.population_rate * dim))


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    shade.require_horizon(OWNER, params.iterations, params.max_evaluations)
    n_init = initial_size(params, np.asarray(lower).shape[0])
    return shade.initial_state(lower, upper, rng, n_init, params.memory_size,
                               params.memory_f_init, params.memory_cr_init)


def generation_numbers(params: Params, evaluations: int,
                       iteration: int) -> tuple[float, float, float, float]:
    """A generation's (p, CR_i floor, F_i cap, F_w factor) for the compiled generation
    (``shade.compiled_ask``): L-SHADE's fixed p, no clamp, F_w = F_i."""
    return float(params.p_best), -math.inf, math.inf, 1.0


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    kernel = shade.compiled()
    if kernel is not None:  # the same generation compiled (algorithms.shade_kernel)
        return shade.compiled_ask(kernel, rng, state,
                                  *generation_numbers(params, state.evaluations, state.iteration))
    # parameters from a random memory entry each (SHADE)
    F, CR = shade.sample_parameters(rng, state)
    # current-to-pbest/1/bin, F on both differences; the archive's deletion keys
    U, keys = shade.generation(rng, state, F, F, CR, params.p_best)
    return evolve(state, F=F, CR=CR, deletion_keys=keys), U


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    return shade.tell_generation(state, X, fitness, n_min=params.min_population_size,
                                 archive_rate=params.archive_rate, **MEMORY,
                                 max_evaluations=params.max_evaluations,
                                 iterations=params.iterations)


ALGORITHM = Algorithm(name="lshade", label="L-SHADE", Params=Params, init=init, ask=ask,
                      tell=tell)
