"""Algorithm 3: the façade Nash game solved by a Gauss-Seidel best-response sweep.

One optimizer state per UAV (any entry of ``algorithms.ALGORITHMS``; FWL-PSO in the paper).
Each state is initialised against the rivals' temporary strategies of §3.3 (``rival_init``);
then for t = 1..T and m = 1..M, UAV m's rivals are fixed at their current best paths
(Algorithm 3, line 12) and its optimizer runs ONE iteration on J_m (lines 10-17), so UAV m
sees the rivals already updated in the same t (docs/fidelity.md §N9).

The subtlety of a moving objective: a personal-best cost stored by UAV m's optimizer was
computed against the rivals of the iteration that found it. ``reevaluate_bests = False``
(default, Algorithm 3 literally) keeps the stored costs; ``True`` re-evaluates UAV m's
personal bests against the current rivals before each of its iterations (N extra
evaluations per UAV per iteration, counted) and rebuilds its global best and attractor.

The runner's ``iterate`` and ``Counter`` drive every step: the algorithms never see the
objective. UAV m's generator is ``run_rng(seed, algorithm, f"facade/uav{m}")`` (m 1-based).
Every player searches Cartesian waypoints (there is no spherical façade encoding), so "spso"
here is SPSO's update rules on that space.
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pandas as pd

from uavbench.algorithms import fwlpso, pso
from uavbench.algorithms.base import Algorithm, stable_order
from uavbench.checks import (
    check_bool,
    check_choice,
    check_known_fields,
    check_positive_int,
    dataclass_fields,
)
from uavbench.experiments.runner import Budget, Counter, iterate, start, with_horizon
from uavbench.experiments.seeding import run_rng
from uavbench.problems.facade.problem import (
    RIVAL_INITS,
    FacadePlayerProblem,
    initial_paths,
    rival_waypoints,
)
from uavbench.problems.facade.scene import FacadeScene


@dataclass(frozen=True)
class GameSettings:
    iterations: int = 150                 # T_m (Table 1)
    reevaluate_bests: bool = False        # False: Algorithm 3 literally (stored costs kept)
    rival_init: str = "straight_line"     # §3.3 "current locations": straight_line | start

    def __post_init__(self) -> None:
        check_positive_int("game", "iterations", self.iterations, 0)
        check_bool("game", "reevaluate_bests", self.reevaluate_bests)
        check_choice("game", "rival_init", self.rival_init, RIVAL_INITS)

    @classmethod
    def from_config(cls, config: Mapping) -> GameSettings:
        return cls(**_known_fields(cls, "game", config))


@dataclass(frozen=True)
class GameResult:
    waypoints: np.ndarray      # (M, K, 3) final best waypoints
    paths: np.ndarray          # (M, K+2, 3) the same with start and target
    best_x: np.ndarray         # (M, D) final best search vectors
    stored: np.ndarray         # (M,) J_G as each optimizer stores it (may be stale)
    costs: np.ndarray          # (M,) J_m of the final profile, re-evaluated
    curve: pd.DataFrame        # iteration, uav, evaluations, best, profile
    evaluations: np.ndarray    # (M,) function evaluations per UAV (re-evaluations included)
    iterations: int
    wall_time: float           # seconds


def make_params(algorithm: Algorithm, overrides: Mapping | None = None) -> Any:
    """The algorithm's ``Params`` with config overrides; an unknown field is refused."""
    return algorithm.Params(**_known_fields(algorithm.Params, f"algorithm.{algorithm.name}",
                                            overrides or {}))


def solve_game(scene: FacadeScene, algorithm: Algorithm, params: Any,
               settings: GameSettings, seed: int) -> GameResult:
    """Run Algorithm 3 and return the final paths and the per-iteration best costs (Fig. 7)."""
    t0 = time.perf_counter()
    M = scene.uavs
    rngs = [run_rng(seed, algorithm.name, f"facade/uav{m + 1}") for m in range(M)]
    counters = [Counter() for _ in range(M)]
    current = initial_paths(scene, settings.rival_init)          # (M, K, 3)
    problems = [FacadePlayerProblem(scene, m, rival_waypoints(current, m)) for m in range(M)]
    # the game's T_m is each swarm's horizon (its schedules, where it has any)
    params = with_horizon(params, Budget(iterations=settings.iterations))
    # lines 3-9: every swarm initialised and evaluated against the temporary strategies
    states = [start(algorithm, params, problems[m], rngs[m], counters[m]) for m in range(M)]
    current = np.stack([_waypoints(algorithm, s, scene) for s in states])
    rows = _record(0, algorithm, states, current, problems, counters)
    for t in range(1, settings.iterations + 1):
        for m in range(M):
            # line 12: fix the rivals at their current best paths
            problems[m] = problems[m].with_rivals(rival_waypoints(current, m))
            if settings.reevaluate_bests:
                states[m] = reevaluate_bests(algorithm, params, states[m], problems[m],
                                             counters[m])
            # lines 10-17: one iteration of UAV m's optimizer on J_m
            states[m] = iterate(algorithm, params, states[m], problems[m], rngs[m], counters[m])
            current[m] = _waypoints(algorithm, states[m], scene)
        rows += _record(t, algorithm, states, current, problems, counters)
    best_x = np.stack([np.asarray(algorithm.best(s)[0], dtype=np.float64) for s in states])
    costs = np.array([problems[m].with_rivals(rival_waypoints(current, m)).evaluate(best_x[m])[0]
                      for m in range(M)])
    used = [_used(c, s) for c, s in zip(counters, states, strict=True)]
    return GameResult(
        waypoints=current.copy(), paths=np.stack([problems[m].decode(best_x[m]) for m in range(M)]),
        best_x=best_x, stored=np.array([algorithm.best(s)[1] for s in states]), costs=costs,
        curve=pd.DataFrame(rows), evaluations=np.array(used), iterations=settings.iterations,
        wall_time=time.perf_counter() - t0)


def reevaluate_bests(algorithm: Algorithm, params: Any, state: pso.State,
                     problem: FacadePlayerProblem, counter: Counter) -> pso.State:
    """Re-evaluate the personal bests against ``problem``'s rivals and rebuild the global best
    (eq. 12) and the social attractor (X_G, or the Fermat-Weber point F of eq. 13)."""
    if not isinstance(state, pso.State):
        raise ValueError(f"game.reevaluate_bests: supported for the PSO family (personal bests "
                         f"Xp/Jp: pso, spso, fwlpso), not {algorithm.name!r}")
    if not state.initialised:
        return state
    Jp = counter.evaluate(problem, state.Xp)
    first = stable_order(Jp)[0]
    previous = state.attractor
    state = replace(state, Jp=Jp, best_x=state.Xp[first], best_f=float(Jp[first]),
                    attractor=state.Xp[first])
    if isinstance(params, fwlpso.Params):
        state = replace(state, attractor=fwlpso.fermat_weber_attractor(params, state, previous))
    return state


def _waypoints(algorithm: Algorithm, state: Any, scene: FacadeScene) -> np.ndarray:
    x = np.asarray(algorithm.best(state)[0], dtype=np.float64)
    return x.reshape(scene.waypoints, 3)


def _used(counter: Counter, state: Any) -> int:
    """Function evaluations: rows computed less the rows discarded unseen (runner's rule)."""
    return counter.computed - int(state.discarded)


def _record(t: int, algorithm: Algorithm, states: list, current: np.ndarray,
            problems: list[FacadePlayerProblem], counters: list[Counter]) -> list[dict]:
    """Per UAV: the stored best J_G (Fig. 7) and J_m of the profile at the end of sweep t
    (re-evaluated against the rivals' bests; one row per UAV, not counted as evaluations)."""
    rows = []
    for m, state in enumerate(states):
        profile = problems[m].with_rivals(rival_waypoints(current, m))
        rows.append({"iteration": t, "uav": m + 1, "evaluations": _used(counters[m], state),
                     "best": float(algorithm.best(state)[1]),
                     "profile": float(profile.evaluate(current[m].ravel())[0])})
    return rows


def _known_fields(cls: type, where: str, config: Mapping) -> dict:
    check_known_fields(where, config, dataclass_fields(cls))
    return dict(config)
