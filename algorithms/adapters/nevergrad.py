"""Any nevergrad optimizer, by its registry name, through nevergrad's ask/tell interface.

Rapin & Teytaud, "Nevergrad - A gradient-free optimization platform" (2018); the optimizer
is ``nevergrad.optimizers.registry[optimizer](parametrization, budget, num_workers)``.

- Search space: ``ng.p.Array(init=box centre)`` with ``set_bounds(lower, upper)`` (nevergrad's
  default "bouncing" method keeps every candidate in the box).
- One iteration asks ``population_size`` candidates (``num_workers``, the batch nevergrad
  plans for) and tells their costs. ``budget`` is nevergrad's own evaluation budget (NGOpt
  picks its algorithm from it and needs one): from the CLI it is the run's budget (the
  evaluations, else population x (iterations + 1)); the runner's budget stops the run in
  any case, and the last batch is cut so nevergrad is never asked past ``budget``.
- Randomness: the parametrization's ``random_state`` is a RandomState seeded from the run's
  Generator; some nevergrad optimizers (TwoPointsDE, NGOpt's choices) also draw from NumPy's
  global generator, so every nevergrad call borrows it seeded from the run's Generator and
  gives the caller's state back (``_common.borrowed_global_random``).
- Infeasibility: nevergrad clips any loss >= 5e20 (``+inf`` included) to 5e20 with a
  ``LossTooLargeWarning``; the adapter tells ``+inf`` as ``Params.infeasible_cost``
  (1e20, under that cap) itself.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from uavbench.algorithms.adapters._common import (
    Engine,
    LibraryState,
    borrowed_global_random,
    require,
    seed_from,
    start_state,
    take,
    told,
)
from uavbench.algorithms.base import Algorithm, clip_to_box
from uavbench.checks import check_positive_int, check_range

# the Hydra node's budget: the run's evaluation budget, else population x (iterations + 1)
CONFIG_OVERRIDES = {"budget": "${uavbench_evaluations:${oc.select:budget.evaluations,null},"
                              "${oc.select:budget.iterations,null},"
                              "${algorithm.params.population_size}}"}


@dataclass(frozen=True)
class Params:
    optimizer: str = "NGOpt"              # a name of nevergrad.optimizers.registry
    population_size: int = 20             # candidates per iteration (num_workers)
    budget: int = 0                       # nevergrad's evaluation budget; 0: the run's
    iterations: int | None = None         # the run's horizon (the runner fills both): 0 budget
    max_evaluations: int | None = None    # = max_evaluations, else N (iterations + 1)
    infeasible_cost: float = 1e20         # the loss told for +inf (under nevergrad's cap)

    def __post_init__(self) -> None:
        if not isinstance(self.optimizer, str) or not self.optimizer:
            raise ValueError(f"nevergrad.optimizer: expected a name of nevergrad's optimizer "
                             f"registry (NGOpt, TwoPointsDE, ...), got {self.optimizer!r}")
        check_positive_int("nevergrad", "population_size", self.population_size, 1)
        check_positive_int("nevergrad", "budget", self.budget, 0)
        for field in ("iterations", "max_evaluations"):
            if getattr(self, field) is not None:
                check_positive_int("nevergrad", field, getattr(self, field), 1)
        check_range("nevergrad", "infeasible_cost", self.infeasible_cost, 1.0, 4.9e20)


def budget_of(params: Params) -> int:
    """nevergrad's evaluation budget: ``budget``, else the run's horizon (its evaluations,
    else population x (iterations + 1)); 0 when neither is known."""
    if params.budget:
        return params.budget
    if params.max_evaluations is not None:
        return params.max_evaluations
    if params.iterations is not None:
        return params.population_size * (params.iterations + 1)
    return 0


def _asked(state: LibraryState, params: Params) -> tuple[LibraryState, np.ndarray]:
    engine, step = take(state, "nevergrad")
    n = params.population_size
    budget = budget_of(params)
    if budget:
        n = min(n, budget - engine.num_ask)  # never past nevergrad's budget
        if n <= 0:
            raise ValueError(f"nevergrad.budget: {budget} evaluations spent before the "
                             f"run's budget; set algorithm.params.budget to the run's budget")
    try:
        candidates = [engine.ask() for _ in range(n)]
    except AssertionError as error:  # e.g. NGOpt's choice of optimizer needs a budget
        raise ValueError(f"nevergrad.optimizer {params.optimizer!r} refused to ask (budget "
                         f"{budget or 'unset'}; NGOpt needs nevergrad.budget > 0): "
                         f"{error}") from None
    X = np.array([np.asarray(c.value, dtype=np.float64) for c in candidates])
    return replace(state, step=step, pending=candidates), clip_to_box(X, state.lower,
                                                                    state.upper)


def init(params: Params, lower: np.ndarray, upper: np.ndarray,
         rng: np.random.Generator) -> tuple[LibraryState, np.ndarray]:
    ng = require("nevergrad", "nevergrad")
    state = start_state(lower, upper, None)
    registry = ng.optimizers.registry
    if params.optimizer not in registry:
        raise ValueError(f"nevergrad.optimizer: unknown name {params.optimizer!r}; e.g. "
                         f"{sorted(n for n in registry if n in ('NGOpt', 'TwoPointsDE', 'CMA', 'PSO', 'DE', 'OnePlusOne'))} "  # noqa: E501
                         f"(nevergrad.optimizers.registry has {len(registry)})")
    with borrowed_global_random(seed_from(rng)):
        space = ng.p.Array(init=(state.lower + state.upper) / 2).set_bounds(state.lower,
                                                                         state.upper)
        space.random_state = np.random.RandomState(seed_from(rng))
        engine = registry[params.optimizer](parametrization=space,
                                            budget=budget_of(params) or None,
                                            num_workers=params.population_size)
    return ask(params, replace(state, engine=Engine(engine)), rng)


def ask(params: Params, state: LibraryState,
        rng: np.random.Generator) -> tuple[LibraryState, np.ndarray]:
    with borrowed_global_random(seed_from(rng)):
        state, X = _asked(state, params)
    return replace(state, tell_seed=seed_from(rng)), X


def tell(params: Params, state: LibraryState, X: np.ndarray,
         fitness: np.ndarray) -> LibraryState:
    fitness = np.asarray(fitness, dtype=np.float64)
    engine, step = take(state, "nevergrad")
    values = np.where(np.isfinite(fitness), fitness, params.infeasible_cost)
    with borrowed_global_random(state.tell_seed):
        for candidate, value in zip(state.pending, values, strict=True):
            engine.tell(candidate, float(value))
    return told(state, X, fitness, step)


ALGORITHM = Algorithm(name="nevergrad", label="nevergrad", Params=Params, init=init, ask=ask,
                      tell=tell)
