"""The compiled TPCSO loser update (algorithms/swarm_kernel.py) against the numpy reference.

Bit for bit: ``tpcso.learn`` (compiled) and ``tpcso.learn_reference`` (numpy, through
``compete``) must return the same losers, velocities and positions from generators in the
same state, and leave them in the same state, on random swarms with cost ties, infinite
costs, odd halves, every phase's attractors and non-finite coordinates.
"""

from __future__ import annotations

import numpy as np
import pytest
from bits import same_bits, special_coordinates, swarm_arrays

from uavbench.algorithms import swarm_kernel, tpcso


def _swarm(rng: np.random.Generator, n: int, dim: int, ties: bool, infs: bool,
           w: float = 1.0) -> tpcso.State:
    lower, upper, X, V, fitness = swarm_arrays(rng, n, dim, ties, infs, tie_levels=3)
    first = int(np.argmin(fitness))
    return tpcso.State(lower=lower, upper=upper, X=X, V=V, fitness=fitness, best_x=X[first],
                       best_f=float(fitness[first]), halves=tpcso.random_halves(n, rng), w=w,
                       initialised=True)


def _both(params: tpcso.Params, state: tpcso.State, current: int, seed: int) -> None:
    attractors = tpcso.phase_attractors(params, state, current)
    fast_rng, slow_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    fast = tpcso.learn(params, state, attractors, fast_rng)
    slow = tpcso.learn_reference(params, state, attractors, slow_rng)
    for a, b in zip(fast, slow, strict=True):
        assert same_bits(a, b)
    assert fast_rng.bit_generator.state == slow_rng.bit_generator.state


@pytest.mark.parametrize("seed", range(8))
@pytest.mark.parametrize("current", [1, 2, 3])
def test_learn_equals_the_numpy_reference(seed: int, current: int) -> None:
    rng = np.random.default_rng(200 + seed)
    n = int(rng.choice([4, 5, 7, 10, 11, 500, 501, 503]))
    dim = int(rng.choice([1, 2, 7, 30]))
    harmonised = bool(seed % 2)
    exemplar = ("mean_of_bests", "other_best", "top_q_mean")[seed % 3]
    params = tpcso.Params(population_size=n, phi=float(rng.random()), harmonised=harmonised,
                          phase2_exemplar=exemplar, top_q=min(3, n // 2))
    state = _swarm(rng, n, dim, ties=seed % 3 == 0, infs=seed % 2 == 0,
                   w=float(rng.random()) if harmonised else 1.0)
    _both(params, state, current, seed)


@pytest.mark.parametrize("seed", range(4))
def test_learn_equals_the_reference_on_non_finite_coordinates(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, dim = 61, 10
    state = _swarm(rng, n, dim, ties=True, infs=True)
    X, V, lower, upper = special_coordinates(rng, state.X, state.V, seed)
    state = tpcso.State(lower=lower, upper=upper, X=X, V=V, fitness=state.fitness,
                        best_x=X[0], halves=state.halves, initialised=True)
    params = tpcso.Params(population_size=n)
    with np.errstate(all="ignore"):
        for current in (1, 2, 3):
            _both(params, state, current, seed)


@pytest.mark.parametrize("seed", range(12))
@pytest.mark.parametrize("exemplar", ["mean_of_bests", "other_best", "top_q_mean"])
def test_phase_attractors_equal_the_numpy_reference(seed: int, exemplar: str) -> None:
    rng = np.random.default_rng(300 + seed)
    n = int(rng.choice([4, 5, 9, 16, 17, 250, 500, 501, 1001]))
    dim = int(rng.choice([1, 2, 3, 8, 30, 65]))
    state = _swarm(rng, n, dim, ties=seed % 3 == 0, infs=seed % 2 == 0)
    X = state.X * np.exp(rng.normal(size=state.X.shape) * 8)  # magnitudes far apart
    X[rng.random(X.shape) < 0.05] = -0.0
    if seed % 4 == 1:
        X[:, 0] = -0.0                                        # a column of -0: the sum is +0
    fitness = np.full(n, np.inf) if seed == 5 else state.fitness  # all infeasible: row order
    state = tpcso.State(lower=state.lower, upper=state.upper, X=X, V=state.V, fitness=fitness,
                        best_x=X[1], halves=state.halves, initialised=True)
    params = tpcso.Params(population_size=n, phase2_exemplar=exemplar, top_q=min(3, n // 2))
    for current in (1, 2, 3):
        reference = tpcso.phase_attractors_reference(params, state, current)
        assert same_bits(tpcso.phase_attractors(params, state, current), reference)
        if dim >= 2:  # the whole-run loop's (tpcso.sweeps): numpy's pairwise mean at D = 1
            ours = swarm_kernel.phase_attractors_kernel(
                X, fitness, *state.halves, state.best_x, current,
                tpcso.EXEMPLARS.index(exemplar), params.top_q)
            assert same_bits(ours, reference), current


@pytest.mark.parametrize("seed", range(3))
def test_learn_with_another_bit_generator_draws_through_numpy(seed: int) -> None:
    # not PCG64: no words to draw from in the compiled pass; numpy draws, the same numbers
    rng = np.random.default_rng(seed)
    params = tpcso.Params(population_size=31)
    state = _swarm(rng, 31, 4, ties=True, infs=False)
    attractors = tpcso.phase_attractors(params, state, 1)
    fast, slow = (np.random.Generator(np.random.MT19937(seed)) for _ in range(2))
    for a, b in zip(tpcso.learn(params, state, attractors, fast),
                    tpcso.learn_reference(params, state, attractors, slow), strict=True):
        assert same_bits(a, b)
    assert same_bits(fast.random(8), slow.random(8))  # the same draws consumed
