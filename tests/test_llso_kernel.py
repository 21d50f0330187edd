"""The compiled LL-PSO generation (algorithms/swarm_kernel.py) against the numpy reference.

Bit for bit: ``llso.learn`` (compiled) and ``llso.learn_reference`` (numpy) must return the
same members, velocities and positions from generators in the same state, and leave them in
the same state, on random swarms with ties, infinite costs, every level pool entry, edge
sizes and non-finite coordinates; the scalar clip helpers must match numpy's on special
values (NaN, +-0, +-inf), and the tell's scatter the numpy scatter.
"""

from __future__ import annotations

import numpy as np
import pytest
from bits import same_bits, special_coordinates, swarm_arrays

from uavbench.algorithms import llso
from uavbench.algorithms.base import stable_order
from uavbench.algorithms.swarm_kernel import absorb


def _swarm(rng: np.random.Generator, n: int, dim: int, ties: bool, infs: bool,
           w: float = 1.0) -> llso.State:
    lower, upper, X, V, fitness = swarm_arrays(rng, n, dim, ties, infs, tie_levels=4)
    return llso.State(lower=lower, upper=upper, X=X, V=V, fitness=fitness, best_x=X[0],
                      records=np.ones(3), w=w)


def _both(params: llso.Params, state: llso.State, nl: int, seed: int) -> None:
    order = stable_order(state.fitness)
    fast_rng, slow_rng = np.random.default_rng(seed), np.random.default_rng(seed)
    fast = llso.learn(params, state, order, nl, fast_rng)
    slow = llso.learn_reference(params, state, order, nl, slow_rng)
    for a, b in zip(fast, slow, strict=True):
        assert same_bits(a, b)
    assert fast_rng.bit_generator.state == slow_rng.bit_generator.state


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("nl", [2, 3, 4, 6, 8, 10, 20, 50])
def test_learn_equals_the_numpy_reference(seed: int, nl: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.choice([2 * nl, 2 * nl + 1, 3 * nl - 1, 500, 503]))
    dim = int(rng.choice([1, 2, 7, 30]))
    harmonised = bool(seed % 2)
    params = llso.Params(population_size=n, level_pool=(nl,), phi=float(rng.random()),
                         harmonised=harmonised)
    state = _swarm(rng, n, dim, ties=seed % 3 == 0, infs=seed % 2 == 0,
                   w=float(rng.random()) if harmonised else 1.0)
    _both(params, state, nl, seed)


@pytest.mark.parametrize("seed", range(4))
def test_learn_equals_the_reference_on_non_finite_coordinates(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, dim, nl = 60, 10, 6
    state = _swarm(rng, n, dim, ties=True, infs=True)
    X, V, lower, upper = special_coordinates(rng, state.X, state.V, seed)
    state = llso.State(lower=lower, upper=upper, X=X, V=V, fitness=state.fitness,
                       best_x=X[0], records=np.ones(3))
    params = llso.Params(population_size=n, level_pool=(nl,))
    with np.errstate(all="ignore"):
        _both(params, state, nl, seed)


@pytest.mark.parametrize("seed", range(3))
def test_absorb_equals_the_numpy_scatter(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n, dim = int(rng.integers(4, 600)), int(rng.integers(1, 31))
    X, J = rng.random((n, dim)), rng.random(n)
    rows = rng.permutation(n)[: int(rng.integers(0, n + 1))]
    Xr, Jr = rng.random((rows.size, dim)), rng.random(rows.size)
    P, F = X.copy(), J.copy()
    P[rows], F[rows] = Xr, Jr
    got = absorb(X, J, rows, Xr, Jr)
    for a, b in zip(got, (P, F), strict=True):
        assert same_bits(a, b)
    assert not np.shares_memory(got[0], X) and not np.shares_memory(got[1], J)


def test_one_joint_draw_is_the_three_draws() -> None:
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    for shape in [(3, 4, 5), (3, 450, 30), (3, 1, 1), (3, 375, 30)]:
        assert same_bits(a.random(shape), np.stack([b.random(shape[1:]) for _ in range(3)]))
    assert a.bit_generator.state == b.bit_generator.state


@pytest.mark.parametrize("seed", range(40))
def test_choose_level_equals_the_numpy_roulette(seed: int) -> None:
    rng = np.random.default_rng(400 + seed)
    size = int(rng.choice([1, 2, 3, 6, 7, 8, 9, 15, 16, 17, 127, 128, 129, 200, 300, 1000]))
    records = rng.random(size) * float(rng.choice([1e-3, 1.0, 10.0, 1e300]))
    if seed % 3 == 0:
        records = np.round(records * 3) / 3            # ties
    if seed % 5 == 0:
        records[rng.random(size) < 0.5] = 0.0
    pressure = float(rng.choice([0.0, 0.5, 7.0, 100.0]))
    for draw in range(20):
        fast, slow = np.random.default_rng(draw), np.random.default_rng(draw)
        assert llso.choose_level(records, pressure, fast) == \
            llso.roulette(llso.level_probabilities(records, pressure), slow)
        assert fast.bit_generator.state == slow.bit_generator.state


@pytest.mark.parametrize("seed", range(3))
def test_learn_with_another_bit_generator_draws_through_numpy(seed: int) -> None:
    # not PCG64: no words to draw from in the compiled pass; numpy draws, the same numbers
    rng = np.random.default_rng(seed)
    n, dim, nl = 40, 5, 4
    params = llso.Params(population_size=n, level_pool=(nl,))
    state = _swarm(rng, n, dim, ties=False, infs=False)
    order = stable_order(state.fitness)
    fast, slow = (np.random.Generator(np.random.MT19937(seed)) for _ in range(2))
    for a, b in zip(llso.learn(params, state, order, nl, fast),
                    llso.learn_reference(params, state, order, nl, slow), strict=True):
        assert same_bits(a, b)
    assert same_bits(fast.random(8), slow.random(8))  # the same draws consumed
