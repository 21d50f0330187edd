"""The PSO family's compiled array work (``algorithms/swarm_kernel.py``) against the numpy
lines it replaces, bit for bit, with the same draws to the last: the kernels tier
(``-m kernels``)."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.algorithms import fwlpso, llso, pso, swarm_kernel, tpcso
from uavbench.algorithms.base import evolve
from uavbench.algorithms.fermat_weber import geometric_median, weiszfeld_numpy

pytestmark = pytest.mark.kernels


def _both(monkeypatch, call):
    """``call()`` with kernels off, then on: the two results."""
    monkeypatch.setenv("UAVBENCH_KERNELS", "off")
    off = call()
    monkeypatch.setenv("UAVBENCH_KERNELS", "on")
    return off, call()


def _cloud(rng, p, dim):
    scale = 10.0 ** rng.uniform(-4, 4, (p, dim))
    return rng.standard_normal((p, dim)) * scale + rng.uniform(-100, 100)


def test_the_self_check_agrees_here():
    assert swarm_kernel.weiszfeld_agrees(weiszfeld_numpy)


@pytest.mark.parametrize("n", [*range(0, 140), 255, 256, 257, 1000, 1031, 4099])
def test_pairwise_sum_is_numpys_sum(n):
    a = _cloud(np.random.default_rng(n), 1, max(n, 1))[0, :n]
    assert swarm_kernel.pairwise_sum(a) == np.sum(a)


@pytest.mark.parametrize("seed", range(40))
def test_weiszfeld_is_numpys(seed):
    rng = np.random.default_rng(seed)
    p = int(rng.integers(1, 300)) if seed % 8 == 0 else int(rng.integers(1, 40))
    dim = int(rng.integers(1, 140))
    P = _cloud(rng, p, dim)
    eta = rng.uniform(0.1, 3.0, p) if seed % 2 else np.ones(p)
    start = None if seed % 3 else rng.standard_normal(dim)
    tol = (1e-300, 1e-9, 1e-3)[seed % 3]
    iterations = int(rng.integers(0, 30))
    ours = swarm_kernel.weiszfeld(P, eta, np.zeros(dim) if start is None else start,
                                  start is None, iterations, tol)
    assert np.array_equal(ours, weiszfeld_numpy(P, eta, iterations, start, tol))


def test_weiszfeld_returns_the_point_it_reaches_eq_14(monkeypatch):
    rng = np.random.default_rng(1)
    P = rng.standard_normal((9, 5))
    off, on = _both(monkeypatch, lambda: geometric_median(P, None, 25, P[6] + 1e-14, 1e-9))
    assert np.array_equal(on, P[6]) and np.array_equal(off, on)


def _pso_state(rng, n, dim, zeros=False):
    lower, upper = -np.ones(dim), np.ones(dim)
    X = rng.uniform(-1, 1, (n, dim))
    if zeros:  # coordinates on the bounds and signed zeros: numpy's tie rules
        X[::3, ::2] = 1.0
        X[1::3, ::2] = -0.0
    return pso.State(lower=lower, upper=upper, vmax=0.5 * (upper - lower), X=X,
                     V=rng.uniform(-1, 1, (n, dim)), Xp=rng.uniform(-1, 1, (n, dim)),
                     Jp=rng.random(n), best_x=X[0], attractor=rng.uniform(-1, 1, dim), w=0.7,
                     initialised=True)


@pytest.mark.parametrize("boundary", ["clip", "mirror"])
@pytest.mark.parametrize("zeros", [False, True])
def test_pso_move_is_numpys(monkeypatch, boundary, zeros):
    rng = np.random.default_rng(4)
    params = pso.Params(population_size=40, boundary=boundary, cognitive=2.5, social=2)
    state = _pso_state(rng, 40, 7, zeros)
    R1, R2 = pso.draw_pair(rng, state.X.shape)
    if zeros:
        R1[::2] = 0.0
    for rows in (slice(None), slice(13, 14), slice(29, None)):
        off, on = _both(monkeypatch, lambda rows=rows: pso.move(params, state, R1[rows],
                                                                R2[rows], rows))
        for a, b in zip(off, on, strict=True):
            assert np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


def _drawn(monkeypatch, call, seed):
    """``call(rng)`` with kernels off, then on, from one seed: results and final states."""
    def run():
        rng = np.random.default_rng(seed)
        return call(rng), rng.bit_generator.state
    return _both(monkeypatch, run)


@pytest.mark.parametrize("nl", [2, 3, 4, 6, 10, 50])
def test_exemplar_draws_are_exemplar_ranks(nl):
    n = 500 if nl != 3 else 29
    size = n // nl
    levels = np.minimum(np.arange(size, n) // size, nl - 1) + 1
    ours, theirs = np.random.default_rng(nl), np.random.default_rng(nl)
    got = swarm_kernel.exemplar_draws(n - size, size, nl, ours)
    want = llso.exemplar_ranks(levels, n - size, size, theirs)
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
    assert ours.bit_generator.state == theirs.bit_generator.state


@pytest.mark.parametrize(("nl", "harmonised"), [(4, False), (6, True), (3, False), (50, False)])
def test_llso_learn_is_numpys(monkeypatch, nl, harmonised):
    params = llso.Params(population_size=150 if nl != 50 else 500, harmonised=harmonised,
                         inertia=0.8)
    rng = np.random.default_rng(nl)
    state, X = llso.init(params, -2 * np.ones(6), 3 * np.ones(6), rng)
    state = llso.tell(params, state, X, rng.random(X.shape[0]))
    state = evolve(state, V=rng.uniform(-5, 5, X.shape), w=0.6)
    order = np.argsort(state.fitness, kind="stable")
    (off, off_rng), (on, on_rng) = _drawn(
        monkeypatch, lambda r: llso.learn(params, state, order, nl, r), nl)
    assert all(np.array_equal(a, b) for a, b in zip(off, on, strict=True))
    assert off_rng == on_rng


@pytest.mark.parametrize(("n", "iteration", "harmonised"), [(60, 0, False), (61, 30, True),
                                                            (500, 45, False)])
def test_tpcso_learn_is_numpys(monkeypatch, n, iteration, harmonised):
    params = tpcso.Params(population_size=n, iterations=60, harmonised=harmonised)
    rng = np.random.default_rng(n)
    state, X = tpcso.init(params, -np.ones(9), np.ones(9), rng)
    state = tpcso.tell(params, state, X, rng.random(n))
    state = evolve(state, V=rng.uniform(-1, 1, X.shape), w=0.9, iteration=iteration)
    attractors = tpcso.phase_attractors(params, state, tpcso.phase(params, iteration))
    (off, off_rng), (on, on_rng) = _drawn(
        monkeypatch, lambda r: tpcso.learn(params, state, attractors, r), n)
    assert all(np.array_equal(a, b) for a, b in zip(off, on, strict=True))
    assert off_rng == on_rng


@pytest.mark.parametrize(("pool", "start"), [("all", "centroid"), ("finite", "previous")])
def test_fermat_weber_point_is_the_attractor(pool, start):
    params = fwlpso.Params(population_size=60, elite_count=20, elite_pool=pool,
                           weiszfeld_start=start)
    rng = np.random.default_rng(8)
    state = _pso_state(rng, 60, 12)
    Jp = rng.random(60)
    Jp[[3, 7, 8]] = np.inf
    Jp[10:14] = Jp[20]  # ties keep index order
    state = evolve(state, Jp=Jp)
    want = fwlpso.fermat_weber_attractor(params, state, state.attractor)
    got = swarm_kernel.fermat_weber_point(state.Xp, state.Jp, 20, pool == "finite",
                                          state.attractor, start == "previous", 25,
                                          fwlpso._tolerance(state))
    assert np.array_equal(got, want)


@pytest.mark.parametrize("n", [0, 1, 2, 3, 31, 64, 65, 250, 251, 1000, 4097])
def test_shuffle_is_numpys_permutation(n):
    for seed in range(4):
        ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
        for rng in (ours, numpys):  # a state with a 32-bit half kept back
            rng.integers(0, 5)
        a = np.arange(n) * 7
        swarm_kernel.shuffle(a, ours)
        assert np.array_equal(a, numpys.permutation(np.arange(n) * 7))
        assert ours.bit_generator.state == numpys.bit_generator.state


def test_the_permutation_and_roulette_self_check_agrees_here():
    assert swarm_kernel.draws_and_rules_agree()


@pytest.mark.parametrize("seed", range(30))
def test_roulette_and_records_are_llsos(seed):
    rng = np.random.default_rng(seed)
    records = rng.random(int(rng.integers(1, 9))) ** 2
    records[rng.random(records.shape[0]) < 0.3] = 1.0  # ties at the maximum
    pressure = float(rng.choice([0.0, 7.0, 60.0]))
    p = swarm_kernel.level_weights(records, pressure)
    assert np.array_equal(p, llso.level_probabilities(records, pressure))
    ours, numpys = np.random.default_rng(seed), np.random.default_rng(seed)
    assert [swarm_kernel.roulette_index(p, ours) for _ in range(50)] == \
        [llso.roulette(p, numpys) for _ in range(50)]
    for a, b in ((rng.normal(), rng.normal()), (1e-101, 3.0), (np.inf, 1.0), (np.inf, np.inf),
                 (2.0, np.inf), (-4.0, -4.0)):
        assert swarm_kernel.relative_improvement(a, b) == llso.relative_improvement(a, b)


def test_row_means_are_numpys():
    assert swarm_kernel.means_agree()
    rng = np.random.default_rng(2)
    for n, dim in ((1, 2), (2, 30), (250, 30), (251, 60), (7, 3)):
        X = rng.standard_normal((n + 9, dim)) * 10.0 ** rng.uniform(-8, 8, (n + 9, dim))
        rows = np.sort(rng.permutation(n + 9)[:n])
        out = np.empty(dim)
        swarm_kernel.rows_mean(X, rows, out)
        assert np.array_equal(out, X[rows].mean(axis=0))


@pytest.mark.parametrize("exemplar", ["mean_of_bests", "other_best", "top_q_mean"])
@pytest.mark.parametrize("n", [60, 61])
def test_phase_targets_and_pairs_are_tpcsos(exemplar, n):
    params = tpcso.Params(population_size=n, iterations=30, phase2_exemplar=exemplar, top_q=4)
    rng = np.random.default_rng(n)
    state, X = tpcso.init(params, -np.ones(6), np.ones(6), rng)
    fitness = rng.integers(0, 9, n).astype(float)  # ties: the stable order and the CSO rule
    state = tpcso.tell(params, state, X, fitness)
    half0, half1 = state.halves
    code = swarm_kernel.OTHER_BEST if exemplar == "other_best" else swarm_kernel.TOP_Q
    q = 1 if exemplar == "mean_of_bests" else 4
    for current in (1, 2, 3):
        want = tpcso.phase_attractors(params, state, current)
        got = swarm_kernel.phase_targets(state.X, state.fitness, half0, half1, state.best_x,
                                         current, code, q)
        assert np.array_equal(got, want)
    ours, numpys = np.random.default_rng(5), np.random.default_rng(5)
    perms = [ours.permutation(h) for h in state.halves]
    got = swarm_kernel.compete_pairs(*perms, state.fitness)
    want = tpcso.pairs(state, numpys)
    assert all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
