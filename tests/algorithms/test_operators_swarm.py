"""LLSO, TPCSO and ACVDEPSO operators on tiny populations, and their runs.

The "reference" tests replay the generator (a deep copy of it) through the documented draw
order and recompute the step by hand, so they check the update rules, the level / pair /
phase bookkeeping and the draw order at once.
"""

from __future__ import annotations

import copy
from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import acvdepso, de, llso, pso, tpcso
from uavbench.experiments.runner import Budget, Counter, iterate, run, start
from uavbench.problems import Sphere


def _told(module, params, fitness: np.ndarray, dim: int = 2, seed: int = 0):
    """A state after init and a first tell with hand-chosen costs; and its generator."""
    rng = np.random.default_rng(seed)
    state, X = module.init(params, np.full(dim, -5.0), np.full(dim, 5.0), rng)
    return module.tell(params, state, X, fitness), rng


# ---- LLSO --------------------------------------------------------------------------------


@pytest.mark.parametrize("nl, sizes", [
    (4, [125] * 4), (6, [83] * 5 + [85]), (8, [62] * 7 + [66]),
    (10, [50] * 10), (20, [25] * 20), (50, [10] * 50),
])
def test_llso_level_sizes_for_np_500(nl: int, sizes: list) -> None:
    np.testing.assert_array_equal(np.diff(llso.level_bounds(500, nl)), sizes)


def test_llso_exemplar_rules() -> None:
    rng = np.random.default_rng(1)
    k1, k2 = llso.exemplar_ranks(2, 5000, 10, rng)
    # level 2: two distinct members of L_1 (ranks 0..9), the better (lower rank) first
    assert (k1 < k2).all() and k1.min() == 0 and k2.max() == 9
    assert len(set(zip(k1.tolist(), k2.tolist(), strict=True))) == 45
    k1, k2 = llso.exemplar_ranks(5, 5000, 10, rng)
    a, b = k1 // 10, k2 // 10
    # level 5: two distinct better levels a < b of 1..4 (0-based 0..3), one member of each
    assert (a < b).all() and a.min() == 0 and b.max() == 3
    assert len(set(zip(a.tolist(), b.tolist(), strict=True))) == 6
    assert set((k1 % 10).tolist()) == set(range(10))


def test_llso_level_probabilities_and_records() -> None:
    p = llso.level_probabilities(np.array([1.0, 0.0, 0.5]), 7.0)
    z = np.array([np.exp(7.0), 1.0, np.exp(3.5)])
    np.testing.assert_allclose(p, z / z.sum(), rtol=1e-14)
    with np.errstate(all="raise"):
        np.testing.assert_array_equal(llso.level_probabilities(np.array([1e300, 0.0]), 7.0),
                                      [1.0, 0.0])
    assert llso.relative_improvement(10.0, 8.0) == pytest.approx(0.2)
    assert llso.relative_improvement(np.inf, 5.0) == 1.0     # docs/fidelity.md §L6: became finite
    assert llso.relative_improvement(np.inf, np.inf) == 0.0  # docs/fidelity.md §L6: infeasible
    assert llso.relative_improvement(0.0, 0.0) == 1.0        # C++: F_prev < 1e-100
    picks = [llso.roulette(np.array([0.5, 0.0, 0.5]), np.random.default_rng(s))
             for s in range(200)]
    assert 1 not in picks and {0, 2} <= set(picks)


@pytest.mark.parametrize("harmonised", [False, True])
def test_llso_generation_against_hand_replay(harmonised: bool) -> None:
    params = llso.Params(population_size=7, level_pool=[3], phi=0.4, harmonised=harmonised,
                         inertia=0.5)
    fitness = np.array([5.0, 1.0, 7.0, 3.0, 6.0, 2.0, 4.0])   # ranks: 1 5 | 3 6 | 0 4 2
    state, rng = _told(llso, params, fitness)
    state = replace(state, V=np.linspace(-1.0, 1.0, 14).reshape(7, 2))
    ref = copy.deepcopy(rng)
    asked, X_new = llso.ask(params, state, rng)
    # replay: roulette draw, then levels 2..3 in one block: exemplar ranks, r1, r2, r3
    llso.roulette(llso.level_probabilities(state.records, 7.0), ref)
    order = np.array([1, 5, 3, 6, 0, 4, 2])
    w = 0.5 if harmonised else 1.0
    members, levels = order[2:], np.array([2, 2, 3, 3, 3])
    k1, k2 = llso.exemplar_ranks(levels, 5, 2, ref)
    assert (k2[:2] < 2).all() and (k2[2:] < 4).all()        # exemplars from better levels
    x, v = state.X[members], state.V[members]
    R1, R2, R3 = ref.random(x.shape), ref.random(x.shape), ref.random(x.shape)
    v = w * R1 * v + R2 * (state.X[order[k1]] - x) + 0.4 * R3 * (state.X[order[k2]] - x)
    np.testing.assert_array_equal(asked.rows, members)
    np.testing.assert_array_equal(X_new, np.clip(x + v, -5.0, 5.0))
    # level 1 (particles 1 and 5) is not asked for and passes unchanged
    new_f = np.arange(5.0) + 0.5                               # best new cost 0.5 < 1
    told = llso.tell(params, asked, X_new, new_f)
    for i in (1, 5):
        np.testing.assert_array_equal(told.X[i], state.X[i])
        np.testing.assert_array_equal(told.V[i], state.V[i])
    assert told.fitness[1] == 1.0 and told.fitness[5] == 2.0
    # the learners take their new positions, costs and velocities (tell's scatter)
    np.testing.assert_array_equal(told.X[members], X_new)
    np.testing.assert_array_equal(told.fitness[members], new_f)
    np.testing.assert_array_equal(told.V[members], v)
    assert told.best_f == 0.5 and told.records[0] == pytest.approx(0.5)   # |1 - 0.5| / 1
    assert told.iteration == 1 and told.levels == 3


def test_llso_evaluations_per_generation_at_np_500() -> None:
    algorithm, params = llso.ALGORITHM, llso.Params()
    problem, rng, counter = Sphere(dim=30), np.random.default_rng(0), Counter()
    state = start(algorithm, params, problem, rng, counter)
    expected, drawn = 500, set()
    for _ in range(150):
        before = counter.computed
        state = iterate(algorithm, params, state, problem, rng, counter)
        assert counter.computed - before == 500 - 500 // state.levels
        expected += 500 - 500 // state.levels
        drawn.add(state.levels)
    assert counter.computed == expected and state.iteration == 150
    assert len(drawn) >= 3


# ---- TPCSO -------------------------------------------------------------------------------


def test_cso_pairing() -> None:
    members = np.array([3, 8, 1, 6, 9, 4, 0, 7])
    fitness = np.array([0.0, 5, 3, 9, 1, 7, 2, 8, 4, 6])
    rng = np.random.default_rng(2)
    ref = copy.deepcopy(rng)
    winners, losers = tpcso.compete(members, fitness, rng)
    # every member in exactly one pair; the winner has the lower cost
    assert sorted(np.concatenate([winners, losers]).tolist()) == sorted(members.tolist())
    assert (fitness[winners] < fitness[losers]).all()
    perm = ref.permutation(members)
    pairs = {frozenset(p) for p in zip(perm[:4].tolist(), perm[4:].tolist(), strict=True)}
    assert {frozenset(p) for p in zip(winners.tolist(), losers.tolist(), strict=True)} == pairs
    # ties: the first of the pair wins (CSO_original: loser only if strictly worse)
    ref = copy.deepcopy(rng)
    winners, losers = tpcso.compete(members, np.zeros(10), rng)
    perm = ref.permutation(members)
    np.testing.assert_array_equal(winners, perm[:4])
    # an odd half leaves one particle out
    winners, losers = tpcso.compete(members[:5], fitness, rng)
    assert winners.shape == (2,) and len(set(winners) | set(losers)) == 4


def test_tpcso_phase_switching() -> None:
    params = tpcso.Params(iterations=150)
    assert [tpcso.phase(params, t) for t in (0, 49, 50, 99, 100, 149)] == [1, 1, 2, 2, 3, 3]
    params = tpcso.Params(iterations=9)
    assert [tpcso.phase(params, t) for t in range(9)] == [1, 1, 1, 2, 2, 2, 3, 3, 3]
    with pytest.raises(ValueError, match=r"tpcso.tau1"):
        tpcso.Params(tau1=0.8, tau2=0.5)
    with pytest.raises(ValueError, match=r"tpcso.phase2_exemplar.*mean_of_bests"):
        tpcso.Params(phase2_exemplar="best")


def test_tpcso_phase2_exemplars_by_hand() -> None:
    X = np.array([[0.0, 0], [2, 0], [4, 4], [6, 2], [1, 1], [3, 5], [5, 3], [7, 7]])
    fitness = np.array([4.0, 1, 3, 2, 8, 6, 5, 7])          # P1 best: 1 then 3; P2: 6 then 5
    state = tpcso.State(lower=np.zeros(2), upper=np.full(2, 10.0), X=X, V=np.zeros_like(X),
                        fitness=fitness, best_x=X[1], best_f=1.0, initialised=True,
                        halves=(np.arange(4), np.arange(4, 8)))
    params = tpcso.Params(population_size=8, top_q=2)
    np.testing.assert_array_equal(tpcso.phase_attractors(params, state, 1), [[3, 1.5], [4, 4]])
    np.testing.assert_array_equal(tpcso.phase_attractors(params, state, 2), [[3.5, 1.5]] * 2)
    other = replace(params, phase2_exemplar="other_best")
    np.testing.assert_array_equal(tpcso.phase_attractors(other, state, 2), [[5, 3], [2, 0]])
    top = replace(params, phase2_exemplar="top_q_mean")     # mean of x1, x3, x6, x5
    np.testing.assert_array_equal(tpcso.phase_attractors(top, state, 2), [[4, 2.5]] * 2)
    np.testing.assert_array_equal(tpcso.phase_attractors(params, state, 3), [[2, 0]] * 2)


@pytest.mark.parametrize("iteration, attractor", [
    (2, "means"), (3, "mean_of_bests"), (5, "mean_of_bests"), (6, "global_best"),
])
def test_tpcso_generation_against_hand_replay(iteration: int, attractor: str) -> None:
    params = tpcso.Params(population_size=8, iterations=9, phi=0.1, top_q=2)
    fitness = np.array([4.0, 1, 3, 2, 8, 6, 5, 7])
    state, rng = _told(tpcso, params, fitness)
    state = replace(state, iteration=iteration, V=np.linspace(-1, 1, 16).reshape(8, 2),
                    best_x=np.array([0.5, -0.5]))
    P1, P2 = state.halves
    ref = copy.deepcopy(rng)
    asked, X_new = tpcso.ask(params, state, rng)
    # replay: pair each half, then r1, r2, r3 for all losers; the attractor of the phase
    (w1, l1), (w2, l2) = (tpcso.compete(h, fitness, ref) for h in (P1, P2))
    win, lose = np.concatenate([w1, w2]), np.concatenate([l1, l2])
    if attractor == "means":
        A = np.concatenate([np.tile(state.X[P1].mean(axis=0), (2, 1)),
                            np.tile(state.X[P2].mean(axis=0), (2, 1))])
    elif attractor == "mean_of_bests":
        b1, b2 = P1[np.argmin(fitness[P1])], P2[np.argmin(fitness[P2])]
        A = np.tile((state.X[b1] + state.X[b2]) / 2, (4, 1))
    else:
        A = np.tile([0.5, -0.5], (4, 1))
    x, v = state.X[lose], state.V[lose]
    R1, R2, R3 = ref.random(x.shape), ref.random(x.shape), ref.random(x.shape)
    v = R1 * v + R2 * (state.X[win] - x) + 0.1 * R3 * (A - x)
    np.testing.assert_array_equal(asked.losers, lose)        # only losers are asked for
    np.testing.assert_allclose(X_new, np.clip(x + v, -5, 5), rtol=0, atol=1e-15)
    told = tpcso.tell(params, asked, X_new, np.full(4, 9.0))
    np.testing.assert_array_equal(told.X[win], state.X[win])  # winners pass unchanged
    np.testing.assert_array_equal(told.fitness[win], fitness[win])
    np.testing.assert_array_equal(told.X[lose], X_new)        # losers absorbed, with their v
    np.testing.assert_array_equal(told.fitness[lose], np.full(4, 9.0))
    np.testing.assert_allclose(told.V[lose], v, rtol=0, atol=1e-15)
    assert told.iteration == iteration + 1


# ---- ACVDEPSO ----------------------------------------------------------------------------


def test_acvdepso_alternation_and_cauchy_step() -> None:
    params = acvdepso.Params(population_size=6, iterations=4, cauchy_scale=0.1)
    state, rng = _told(acvdepso, params, np.array([3.0, 1.0, 4.0, 1.5, 9.0, 2.6]))
    assert acvdepso.ALGORITHM.best(state)[1] == 1.0
    # iteration 1 (odd): the PSO move of algorithms/pso.py with attractor g
    ref = copy.deepcopy(rng)
    asked, X = acvdepso.ask(params, state, rng)
    R1, R2 = ref.random((6, 2)), ref.random((6, 2))
    V_ref, X_ref = pso.move(params, state, R1, R2, slice(None))
    np.testing.assert_array_equal(X, X_ref)
    state = acvdepso.tell(params, asked, X, np.full(6, 5.0))  # no personal best improves
    assert state.cauchy_next and state.iteration == 0
    np.testing.assert_array_equal(state.V, V_ref)
    # the Cauchy step: g' = clip(g + lambda_1 (X_U - X_L) o c), lambda_1 = 0.1 (1 - 1/4)
    ref = copy.deepcopy(rng)
    asked, G = acvdepso.ask(params, state, rng)
    g_ref = np.clip(state.best_x + 0.075 * 10.0 * ref.standard_cauchy(2), -5, 5)
    np.testing.assert_allclose(G, g_ref[None, :], rtol=1e-15, atol=0)
    equal = acvdepso.tell(params, asked, G, np.array([1.0]))   # equal cost: refused
    assert equal.best_f == 1.0 and not np.array_equal(equal.best_x, G[0])
    state = acvdepso.tell(params, asked, G, np.array([0.5]))   # better: accepted
    assert state.best_f == 0.5 and np.array_equal(state.best_x, G[0])
    assert state.iteration == 1 and state.w == pytest.approx(0.98)
    # iteration 2 (even): DE/rand/1/bin on the personal-best archive
    ref = copy.deepcopy(rng)
    asked, U = acvdepso.ask(params, state, rng)
    a, b, c = de.distinct_others(ref, 6, 3).T
    cross = de.binomial_mask(ref, 6, 2, 0.9)
    Xp = state.Xp
    U_ref = np.where(cross, np.clip(Xp[a] + 0.5 * (Xp[b] - Xp[c]), -5, 5), Xp)
    np.testing.assert_array_equal(U, U_ref)
    told = acvdepso.tell(params, asked, U, np.array([0.1, 1.0, 9.0, 0.2, 9.0, 9.0]))
    accepted = np.array([True, False, False, True, False, False])   # strict "<" against J_p
    np.testing.assert_array_equal(told.Xp[accepted], U[accepted])
    np.testing.assert_array_equal(told.Xp[~accepted], Xp[~accepted])
    np.testing.assert_array_equal(told.X[accepted], U[accepted])     # the swarm follows
    np.testing.assert_array_equal(told.X[~accepted], state.X[~accepted])
    np.testing.assert_array_equal(told.V, state.V)                   # DE leaves V alone
    assert told.best_f == 0.1 and told.cauchy_next
    # at t = T the Cauchy scale is 0: g' = g
    last = replace(told, iteration=3)
    np.testing.assert_array_equal(acvdepso.ask(params, last, rng)[1][0], last.best_x)


# ---- runs: evaluation counts, determinism, bounds, convergence, infeasible starts ---------

SMALL_POOL = {"level_pool": (4, 6, 8, 10)}
CASES = {
    "llso": (llso.ALGORITHM, SMALL_POOL),
    "llso_harmonised": (llso.ALGORITHM, {**SMALL_POOL, "harmonised": True}),
    "tpcso": (tpcso.ALGORITHM, {"iterations": 60}),
    "tpcso_resplit_other": (tpcso.ALGORITHM, {"iterations": 60, "split": "resplit",
                                              "phase2_exemplar": "other_best"}),
    "acvdepso": (acvdepso.ALGORITHM, {"iterations": 60}),
}


@pytest.mark.parametrize("name, total", [("tpcso", 38_000), ("acvdepso", 75_650)])
def test_evaluation_counts_at_paper_settings(name: str, total: int) -> None:
    algorithm = CASES[name][0]
    result = run(algorithm, algorithm.Params(), Sphere(dim=30), Budget(150),
                 np.random.default_rng(0))
    assert result.evaluations == total and result.iterations == 150
    per_iteration = (total - 500) // 150
    np.testing.assert_array_equal(np.diff(result.curve["evaluations"]),
                                  np.full(150, per_iteration))


def test_reconstructed_labels() -> None:
    assert tpcso.ALGORITHM.reconstructed and "reconstructed" in tpcso.ALGORITHM.label
    assert acvdepso.ALGORITHM.reconstructed and "reconstructed" in acvdepso.ALGORITHM.label
    assert not llso.ALGORITHM.reconstructed
