"""The Weiszfeld step (eqs. 4, 14) against a geometric median computed another way, and its
machine-independent sums (``weighted_rows``, ``euclidean_norm``) against exact ones."""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from scipy.optimize import minimize

from uavbench.algorithms.fermat_weber import euclidean_norm, geometric_median, weighted_rows


def _scipy_median(points, weights):
    def total(y):
        return float(np.sum(weights * np.linalg.norm(points - y, axis=1)))

    def grad(y):
        diff = y - points
        return np.sum(weights[:, None] * diff / np.linalg.norm(diff, axis=1)[:, None], axis=0)

    y0 = points.mean(axis=0) + 1e-3
    res = minimize(total, y0, jac=grad, method="BFGS", options={"gtol": 1e-12, "maxiter": 10_000})
    return res.x


@pytest.mark.parametrize("seed", range(5))
def test_matches_scipy_minimisation(seed):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(25, 6)) * rng.uniform(0.5, 3.0, size=6)
    weights = rng.uniform(0.5, 2.0, size=25)
    ours = geometric_median(points, weights, iterations=2000)
    assert np.linalg.norm(ours - _scipy_median(points, weights)) < 1e-6


def test_unit_weights_default_and_collinear_points():
    points = np.array([[0.0], [1.0], [10.0]])
    # the median of three points on a line is the middle one
    assert np.allclose(geometric_median(points, iterations=200), [1.0], atol=1e-6)


def test_start_at_a_point_stays_there_eq_14():
    rng = np.random.default_rng(3)
    points = rng.normal(size=(10, 4))
    out = geometric_median(points, iterations=25, start=points[4])
    assert np.array_equal(out, points[4])


def test_start_at_centroid_moves_towards_the_median():
    points = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [10.0, 10.0]])
    centroid = points.mean(axis=0)
    out = geometric_median(points, iterations=25)
    assert not np.allclose(out, centroid)

    def total(y):
        return np.linalg.norm(points - y, axis=1).sum()

    assert total(out) < total(centroid)
    assert np.array_equal(geometric_median(points, iterations=0), centroid)


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="weights"):
        geometric_median(np.ones((3, 2)), weights=np.array([1.0, -1.0, 1.0]))
    with pytest.raises(ValueError, match="points"):
        geometric_median(np.ones(3))


def test_weighted_rows_adds_the_rows_in_order():
    # sum_i w_i P_i, one Python float at a time: a product, then a sum (no BLAS order)
    rng = np.random.default_rng(1)
    for p, dim in ((1, 1), (7, 30), (129, 1), (129, 30), (500, 3)):
        P = rng.normal(size=(p, dim)) * 10.0 ** rng.uniform(-4, 4)
        w = rng.uniform(0.0, 1.0, size=p)
        out = weighted_rows(w, P)
        for k in range(dim):
            total = float(w[0]) * float(P[0, k])
            for i in range(1, p):
                total = total + float(w[i]) * float(P[i, k])
            assert out[k] == total, (p, dim, k)


def test_the_norm_is_the_rounded_sum_of_squares():
    # the tolerances' norm (fsum of the rounded squares), not BLAS's ddot
    # (exact: the rounded sum of the exact Fractions; np.linalg.norm misses 11 of these 100)
    rng = np.random.default_rng(5)
    for dim in (1, 3, 30, 64) * 25:
        v = rng.normal(size=dim) * 10.0 ** rng.uniform(-3, 3)
        expected = math.sqrt(float(sum(Fraction(float(x) * float(x)) for x in v)))
        assert euclidean_norm(v) == expected
    assert euclidean_norm(np.array([3.0, 4.0])) == 5.0


def test_a_step_by_hand_eq_14():
    # points (0, 0), (3, 0), (0, 4) from F_1 = (1, 1): distances sqrt(2), sqrt(5), sqrt(10);
    # F_2 = (sum X_i / d_i) / (sum 1 / d_i)
    points = np.array([[0.0, 0.0], [3.0, 0.0], [0.0, 4.0]])
    inv = 1.0 / np.sqrt([2.0, 5.0, 10.0])
    expected = (inv[:, None] * points).sum(axis=0) / inv.sum()
    out = geometric_median(points, iterations=1, start=np.array([1.0, 1.0]))
    assert np.allclose(out, expected, rtol=1e-15, atol=0.0)
