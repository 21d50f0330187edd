"""jSO: iL-SHADE with a weighted current-to-pBest-w/1 mutation (the CEC 2017 winner's lineage).

J. Brest, M. S. Maucec, B. Boskovic, "Single objective real-parameter optimization:
algorithm jSO", IEEE CEC 2017. jSO is iL-SHADE (Brest et al., CEC 2016: L-SHADE with the
memory update averaged with the old entry and a last memory entry fixed at 0.9) with:

- current-to-pBest-w/1: v_i = x_i + F_w (x_pbest - x_i) + F_i (x_r1 - x_r2), where
  F_w = 0.7 F_i while nfe < 0.2 max_nfe, 0.8 F_i while nfe < 0.4 max_nfe, else 1.2 F_i;
- p linear in nfe / max_nfe between p_max = 0.25 and p_min = p_max / 2;
- H = 5, M_F = 0.3 and M_CR = 0.8 at start, the last entry of both fixed at 0.9;
- CR_i >= 0.7 while nfe < 0.25 max_nfe, CR_i >= 0.6 while nfe < 0.5 max_nfe;
  F_i <= 0.7 while nfe < 0.6 max_nfe;
- N_init = round(25 ln(D) sqrt(D)), N_min = 4 (LPSR as L-SHADE), |A| = N (iL-SHADE rate 1).

The direction of the p schedule is a field: ``p_direction: decreasing`` (p_max -> p_min,
the reading this suite takes of jSO's "p_max = 0.25, p_min = p_max / 2") or
``increasing`` (iL-SHADE's formula p = (p_max - p_min) nfe / max_nfe + p_min). The clock
(nfe / max_nfe or generations / G) is ``shade.progress``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uavbench.algorithms import shade
from uavbench.algorithms.base import Algorithm, evolve
from uavbench.checks import check_choice, check_positive_int, check_range

OWNER = "jso"
MEMORY = {"averaged": True, "fixed_last": True}  # iL-SHADE / jSO: (mean_WL + M_k) / 2, last fixed
CR_FLOORS = ((0.25, 0.7), (0.5, 0.6))         # jSO: CR_i >= 0.7 before 25 %, >= 0.6 before 50 %
F_CAP = (0.6, 0.7)                            # jSO: F_i <= 0.7 before 60 % of the run
FW_STAGES = ((0.2, 0.7), (0.4, 0.8))          # jSO: F_w = 0.7 F before 20 %, 0.8 F before 40 %
FW_LATE = 1.2                                 # jSO: F_w = 1.2 F afterwards


@dataclass(frozen=True)
class Params:
    population_size: int | None = None    # N_init; None: round(population_factor ln(D) sqrt(D))
    population_factor: float = 25.0       # jSO: N_init = 25 ln(D) sqrt(D)
    min_population_size: int = 4          # N_min = 4 (jSO)
    memory_size: int = 5                  # H = 5 (jSO)
    archive_rate: float = 1.0             # |A| = N (iL-SHADE / jSO)
    p_max: float = 0.25                   # jSO
    p_min: float = 0.125                  # jSO: p_max / 2
    p_direction: str = "decreasing"       # p_max -> p_min (brief's reading) | "increasing"
    memory_f_init: float = 0.3            # M_F at start (jSO)
    memory_cr_init: float = 0.8           # M_CR at start (jSO)
    fixed_memory: float = 0.9             # the last entry M_F,H = M_CR,H = 0.9 (iL-SHADE / jSO)
    iterations: int | None = None         # G_max horizon; None: the run's iteration budget
    max_evaluations: int | None = None    # max_nfe horizon; None: the run's evaluation budget

    def __post_init__(self) -> None:
        shade.check_population(OWNER, self.population_size, self.min_population_size)
        check_range(OWNER, "population_factor", self.population_factor, 0.0, 1000.0)
        check_positive_int(OWNER, "memory_size", self.memory_size, 2)
        check_range(OWNER, "archive_rate", self.archive_rate, 0.0, 100.0)
        check_range(OWNER, "p_max", self.p_max, 0.0, 1.0)
        check_range(OWNER, "p_min", self.p_min, 0.0, 1.0)
        if self.p_min > self.p_max:
            raise ValueError(f"{OWNER}.p_min: must be <= p_max ({self.p_max}), got {self.p_min}")
        check_choice(OWNER, "p_direction", self.p_direction, ("decreasing", "increasing"))
        check_range(OWNER, "memory_f_init", self.memory_f_init, 0.0, 1.0)
        check_range(OWNER, "memory_cr_init", self.memory_cr_init, 0.0, 1.0)
        check_range(OWNER, "fixed_memory", self.fixed_memory, 0.0, 1.0)
        shade.check_horizon(OWNER, self.iterations, self.max_evaluations)


State = shade.State


def initial_size(params: Params, dim: int) -> int:
    """N_init = round(25 ln(D) sqrt(D)) (jSO), at least N_min; or the given population_size."""
    if params.population_size is not None:
        return params.population_size
    n = shade.round_half_up(params.population_factor * np.log(dim) * np.sqrt(dim))
    return max(params.min_population_size, n)


def p_schedule(params: Params, spent: float) -> float:
    """jSO: p linear in the fraction of the run spent, between p_max and p_min."""
    if params.p_direction == "decreasing":
        return params.p_max - (params.p_max - params.p_min) * spent
    return params.p_min + (params.p_max - params.p_min) * spent


def weighted_scale(F: np.ndarray, spent: float) -> np.ndarray:
    """jSO: F_w = 0.7 F (before 20 % of the run), 0.8 F (before 40 %), else 1.2 F."""
    for stop, factor in FW_STAGES:
        if spent < stop:
            return factor * F
    return FW_LATE * F


def clamp_by_stage(F: np.ndarray, CR: np.ndarray, spent: float) -> tuple[np.ndarray, np.ndarray]:
    """jSO: CR_i = max(CR_i, 0.7) before 25 %, max(CR_i, 0.6) before 50 %;
    F_i = min(F_i, 0.7) before 60 %."""
    for stop, floor in CR_FLOORS:
        if spent < stop:
            CR = np.maximum(CR, floor)
            break
    if spent < F_CAP[0]:
        F = np.minimum(F, F_CAP[1])
    return F, CR


def stage_values(spent: float) -> tuple[float, float, float]:
    """``clamp_by_stage``'s and ``weighted_scale``'s numbers at ``spent``: (the CR_i floor,
    the F_i cap, the F_w factor), -inf and +inf where no clamp applies (jSO)."""
    floor, factor = -math.inf, FW_LATE
    for stop, value in CR_FLOORS:
        if spent < stop:
            floor = value
            break
    for stop, value in FW_STAGES:
        if spent < stop:
            factor = value
            break
    return floor, F_CAP[1] if spent < F_CAP[0] else math.inf, factor


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[State, np.ndarray]:
    shade.require_horizon(OWNER, params.iterations, params.max_evaluations)
    n_init = initial_size(params, np.asarray(lower).shape[0])
    return shade.initial_state(lower, upper, rng, n_init, params.memory_size,
                               params.memory_f_init, params.memory_cr_init,
                               fixed_value=params.fixed_memory)


def generation_numbers(params: Params, evaluations: int,
                       iteration: int) -> tuple[float, float, float, float]:
    """A generation's (p, CR_i floor, F_i cap, F_w factor) for the compiled generation
    (``shade.compiled_ask``), at the fraction of the run spent after ``evaluations`` rows
    and ``iteration`` generations: ``p_schedule`` and ``stage_values``."""
    spent = shade.progress(evaluations, iteration, params.max_evaluations, params.iterations)
    return (p_schedule(params, spent), *stage_values(spent))


def ask(params: Params, state: State, rng: np.random.Generator) -> tuple[State, np.ndarray]:
    kernel = shade.compiled()
    if kernel is not None:  # the same generation compiled (algorithms.shade_kernel)
        return shade.compiled_ask(kernel, rng, state,
                                  *generation_numbers(params, state.evaluations, state.iteration))
    spent = shade.progress(state.evaluations, state.iteration, params.max_evaluations,
                           params.iterations)
    # parameters from a random memory entry each (SHADE), then jSO's stage clamps
    F, CR = clamp_by_stage(*shade.sample_parameters(rng, state), spent)
    # current-to-pBest-w/1/bin with this generation's p; the archive's deletion keys
    U, keys = shade.generation(rng, state, F, weighted_scale(F, spent), CR,
                               p_schedule(params, spent))
    return evolve(state, F=F, CR=CR, deletion_keys=keys), U


def tell(params: Params, state: State, X: np.ndarray, fitness: np.ndarray) -> State:
    return shade.tell_generation(state, X, fitness, n_min=params.min_population_size,
                                 archive_rate=params.archive_rate, **MEMORY,
                                 max_evaluations=params.max_evaluations,
                                 iterations=params.iterations)


ALGORITHM = Algorithm(name="jso", label="jSO", Params=Params, init=init, ask=ask, tell=tell)
