"""Operators of the PSO family on tiny hand-made swarms (eqs. (11), (14)-(19)), and SPSO's
exactness."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import fwlpso, pso, spso
from uavbench.algorithms.base import clip_to_box, improve_personal_best, stable_order
from uavbench.experiments.runner import Budget, Counter, run, start
from uavbench.problems import Sphere


def _state(params, X, V, Xp, Jp, attractor, w=1.0):
    lower, upper = np.zeros(2), np.ones(2) * 10
    return pso.State(lower=lower, upper=upper, vmax=np.array([2.0, 2.0]), X=X, V=V, Xp=Xp,
                     Jp=Jp, best_x=attractor, best_f=0.0, attractor=attractor, w=w,
                     initialised=True)


def test_velocity_and_position_clamps_eqs_16_18():
    V = np.array([[3.0, -0.5], [-4.0, 1.0]])
    assert np.array_equal(clip_to_box(V, -np.full(2, 2.0), np.full(2, 2.0)),
                          [[2.0, -0.5], [-2.0, 1.0]])
    X = np.array([[11.0, 5.0], [-1.0, 10.0]])
    assert np.array_equal(clip_to_box(X, np.zeros(2), np.full(2, 10.0)), [[10, 5], [0, 10]])


def test_move_by_hand_eq_15_to_18():
    params = pso.Params(population_size=2, cognitive=1.0, social=2.0)
    X = np.array([[1.0, 9.0], [5.0, 5.0]])
    V = np.array([[0.5, 1.5], [0.0, 0.0]])
    Xp = np.array([[2.0, 9.0], [5.0, 5.0]])
    state = _state(params, X, V, Xp, np.array([1.0, 2.0]), attractor=np.array([3.0, 9.0]),
                   w=0.5)
    R1 = np.array([[1.0, 1.0], [0.5, 0.5]])
    R2 = np.array([[0.5, 0.0], [1.0, 1.0]])
    newV, newX = pso.move(params, state, R1, R2, slice(None))
    # particle 0: v = 0.5*[0.5, 1.5] + [1, 0] + 2*0.5*[2, 0] = [3.25, 0.75] -> clamp [2, 0.75]
    # x = [3, 9.75]; particle 1: v = 0 + 0 + 2*[-2, 4] = [-4, 8] -> [-2, 2]; x = [3, 7]
    assert np.allclose(newV, [[2.0, 0.75], [-2.0, 2.0]])
    assert np.allclose(newX, [[3.0, 9.75], [3.0, 7.0]])
    mirror = replace(params, boundary="mirror")
    state = replace(state, X=np.array([[9.9, 5.0], [5.0, 5.0]]))
    V2, X2 = pso.move(mirror, state, np.zeros((2, 2)), np.zeros((2, 2)), slice(None))
    # particle 0 leaves through x = 10 along axis 0: its velocity there is negated, x clipped
    assert np.allclose(X2[0], [10.0, 5.75]) and np.allclose(V2[0], [-0.25, 0.75])


def test_one_draw_of_r1_and_r2_is_two_draws():
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    R1, R2 = pso.draw_pair(a, (7, 4))
    assert np.array_equal(R1, b.random((7, 4))) and np.array_equal(R2, b.random((7, 4)))
    assert a.random() == b.random()  # the generators stay in step


def test_the_asynchronous_move_of_a_tail_eq_15_to_18():
    # ask moves only the rows from the cursor on, with the R1, R2 rows of those particles
    params = pso.Params(population_size=2, cognitive=1.0, social=2.0)
    X = np.array([[1.0, 9.0], [5.0, 5.0]])
    state = _state(params, X, np.zeros((2, 2)), X.copy(), np.array([1.0, 2.0]),
                   attractor=np.array([3.0, 9.0]), w=0.5)
    R = np.array([[[1.0, 1.0], [0.25, 0.5]], [[0.5, 0.0], [0.5, 0.25]]])
    V, Xn = pso.move(params, state, R[0][1:], R[1][1:], slice(1, None))
    # particle 1: v = 0 + 0 + 2 * [0.5, 0.25] * [-2, 4] = [-2, 2]; x = [3, 7]
    assert np.array_equal(V, [[-2.0, 2.0]]) and np.array_equal(Xn, [[3.0, 7.0]])


def test_personal_best_is_strict_eq_19():
    Xp = np.array([[0.0], [0.0], [0.0]])
    X = np.array([[1.0], [2.0], [3.0]])
    Xp2, Jp2 = improve_personal_best(Xp, np.array([1.0, 1.0, np.inf]), X,
                                     np.array([0.5, 1.0, np.inf]))
    assert np.array_equal(Xp2.ravel(), [1.0, 0.0, 0.0])   # equal cost and inf vs inf: kept
    assert np.array_equal(Jp2, [0.5, 1.0, np.inf])


def test_stable_order_keeps_ties_in_index_order():
    assert stable_order(np.array([np.inf, 2.0, np.inf, 2.0])).tolist() == [1, 3, 0, 2]


def test_inertia_damps_once_per_iteration():
    result_w = []
    params = pso.Params(population_size=10)
    problem = Sphere(dim=3)
    rng = np.random.default_rng(0)
    counter = Counter()
    state = start(pso.ALGORITHM, params, problem, rng, counter)
    for _ in range(3):
        result_w.append(state.w)
        state, X = pso.ask(params, state, rng)
        state = pso.tell(params, state, X, problem.evaluate(X))
    assert np.allclose(result_w, [1.0, 0.98, 0.98 ** 2])


def _sequential_spso(params, problem, iterations, seed):
    """The reference code's particle-by-particle loop (SPSO_MAIN.m), written plainly."""
    rng = np.random.default_rng(seed)
    lower, upper = problem.bounds
    n, d = params.population_size, problem.dim
    vmax = params.velocity_fraction * (upper - lower)
    while True:  # redraw until one particle is feasible
        X = lower + (upper - lower) * rng.random((n, d))
        V = np.zeros((n, d))
        f = problem.evaluate(X)
        if np.isfinite(f).any():
            break
    P, Pf = X.copy(), f.copy()
    g = int(np.argmin(Pf))
    gx, gf = P[g].copy(), Pf[g]
    w = params.inertia
    for _ in range(iterations):
        R1, R2 = rng.random((n, d)), rng.random((n, d))
        for i in range(n):
            v = (w * V[i] + params.cognitive * R1[i] * (P[i] - X[i])
                 + params.social * R2[i] * (gx - X[i]))
            v = np.clip(v, -vmax, vmax)
            x = X[i] + v
            out = (x < lower) | (x > upper)
            v[out] = -v[out]
            X[i], V[i] = np.clip(x, lower, upper), v
            fi = problem.evaluate(X[i][None])[0]
            if fi < Pf[i]:
                P[i], Pf[i] = X[i], fi
                if Pf[i] < gf:
                    gx, gf = P[i].copy(), Pf[i]
        w *= params.inertia_damping
    return gx, gf


class _InfeasibleCorner(Sphere):
    """Sphere, but +inf where the first coordinate is below 3 (most random swarms)."""

    def evaluate(self, X):
        f = super().evaluate(X)
        return np.where(np.asarray(X)[:, 0] < 3.0, np.inf, f)


@pytest.mark.parametrize("batching", ["exact", "speculative"])
def test_asynchronous_spso_equals_the_sequential_loop(batching):
    params = spso.Params(population_size=12, batching=batching)
    problem = _InfeasibleCorner(dim=4, lower_bound=-5.0, upper_bound=5.0)
    result = run(spso.ALGORITHM, params, problem, Budget(iterations=6), np.random.default_rng(7),
                 max_redraws=1000)
    gx, gf = _sequential_spso(params, problem, 6, 7)
    assert result.best_f == gf
    assert np.array_equal(result.best_x, gx)
    # exact: one particle an ask, nothing discarded; speculative: the tail was cut and re-asked
    assert (result.evaluations_discarded > 0) == (batching == "speculative")
    # every redraw is counted: evaluations = redraws*N + N + T*N
    assert (result.evaluations - 12 * 7) % 12 == 0


def test_fwlpso_attractor_is_the_median_of_the_elites():
    params = fwlpso.Params(population_size=30, elite_count=5)
    problem = Sphere(dim=3)
    rng = np.random.default_rng(1)
    state = start(fwlpso.ALGORITHM, params, problem, rng, Counter())
    elites = state.Xp[np.argsort(state.Jp, kind="stable")[:5]]
    def total(y):
        return np.linalg.norm(elites - y, axis=1).sum()
    assert total(state.attractor) <= total(elites.mean(axis=0)) + 1e-12
    assert np.array_equal(state.best_x, elites[0])            # reported: the best elite
    assert not np.allclose(state.attractor, state.best_x)     # not silently gbest-PSO


def _fwlpso_state(Xp, Jp):
    lower, upper = np.zeros(Xp.shape[1]), np.full(Xp.shape[1], 10.0)
    return fwlpso.State(lower=lower, upper=upper, vmax=upper, X=Xp, V=np.zeros_like(Xp), Xp=Xp,
                        Jp=Jp, best_x=Xp[0], attractor=Xp[0], w=1.0, initialised=True)


def test_fwlpso_elite_pool_by_hand_eq_11():
    # the 3 best by a stable sort: rows 1 and 3, then row 0, the first of the infinite costs
    Xp = np.array([[0.0, 0.0], [2.0, 2.0], [9.0, 9.0], [4.0, 2.0]])
    state = _fwlpso_state(Xp, np.array([np.inf, 1.0, np.inf, 2.0]))
    finite = fwlpso.Params(population_size=4, elite_count=3, elite_pool="finite")
    # "finite": rows 1 and 3 only; their centroid is equidistant from both, a fixed point
    assert np.array_equal(fwlpso.fermat_weber_attractor(finite, state, None), [3.0, 2.0])
    # "all", no step: the centroid of rows 1, 3 and 0
    every = fwlpso.Params(population_size=4, elite_count=3, weiszfeld_iterations=0)
    assert np.allclose(fwlpso.fermat_weber_attractor(every, state, None), [2.0, 4.0 / 3.0])
    # a previous F on an elite: eq. (14)'s second branch returns that elite
    warm = replace(finite, weiszfeld_start="previous")
    assert np.array_equal(fwlpso.fermat_weber_attractor(warm, state, Xp[3].copy()), Xp[3])


def test_fwlpso_refuses_bad_fields():
    with pytest.raises(ValueError, match="fwlpso.elite_count"):
        fwlpso.Params(population_size=10, elite_count=11)
    with pytest.raises(ValueError, match="population_size"):
        pso.Params(population_size=-5)
    with pytest.raises(ValueError, match=r"boundary: expected one of \['clip', 'mirror'\]"):
        pso.Params(boundary="reflect")
