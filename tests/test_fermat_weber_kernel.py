"""The compiled Weiszfeld steps (algorithms/fermat_weber_kernel.py) against the numpy reference.

Bit for bit: each compiled piece repeats one numpy call (einsum's row sums of squares, the
pairwise ``sum``) or ``weighted_rows`` (the rows added in order, not BLAS's ``@``), and
``geometric_median`` repeats ``geometric_median_reference`` on random points of many
shapes, with ties, starts on a point (eq. 14, second branch), weights, infinite and NaN
coordinates.
"""

from __future__ import annotations

import math
from fractions import Fraction

import numpy as np
import pytest
from bits import same_bits

from uavbench.algorithms import fermat_weber_kernel as kernel
from uavbench.algorithms.fermat_weber import (
    euclidean_norm,
    geometric_median,
    geometric_median_reference,
    kernel_agrees,
    weighted_rows,
)


def test_this_machine_takes_the_compiled_steps():
    # the probe geometric_median runs before it compiles; False would mean the reference
    assert kernel_agrees()


def _points(rng: np.random.Generator, p: int, dim: int) -> np.ndarray:
    return rng.normal(size=(p, dim)) * 10.0 ** rng.uniform(-4, 4)


@pytest.mark.parametrize("dim", range(1, 65))
def test_row_square_norms_equal_einsum(dim):
    rng = np.random.default_rng(dim)
    for p in (1, 2, 7, 25, 130):
        P, F = _points(rng, p, dim), rng.normal(size=dim)
        diff = P - F
        d = np.empty(p)
        kernel.row_square_norms(P, F, d)
        assert same_bits(d, np.einsum("ij,ij->i", diff, diff))


@pytest.mark.parametrize("dim", range(1, 42))
def test_the_norms_from_the_transpose_equal_the_rows(dim):
    rng = np.random.default_rng(100 + dim)
    for p in (1, 2, 3, 5, 7, 8, 25, 33, 130):
        P, F = _points(rng, p, dim), rng.normal(size=dim)
        rows, columns = np.empty(p), np.full(p, np.nan)
        kernel.row_square_norms(P, F, rows)
        kernel.columns_square_norms(np.ascontiguousarray(P.T), F, columns,
                                    np.full(p, 7.0), np.full(p, -3.0))  # stale scratch
        assert same_bits(columns, rows), (p, dim)


@pytest.mark.parametrize("dim", [1, 2, 3, 4, 5, 7, 8, 9, 16, 17, 30, 31, 33, 64, 65])
def test_weighted_point_sum_equals_the_rows_added_in_order(dim):
    rng = np.random.default_rng(dim)
    for p in (*range(1, 41), 64, 127, 128, 129, 140, 300, 500):
        P, w = _points(rng, p, dim), rng.uniform(0.0, 1.0, size=p)
        out = np.empty(dim)
        kernel.weighted_point_sum(w, P, out)
        assert same_bits(out, weighted_rows(w, P)), (p, dim)
        if p in (1, 7, 129) and dim in (1, 30):  # in order, one Python float at a time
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


def _case(rng: np.random.Generator, trial: int):
    dim = int(rng.integers(1, 65))
    p = int(rng.integers(1, 300 if trial % 6 == 0 else 40))
    P, mode = _points(rng, p, dim), trial % 8
    if mode == 1:
        P = np.round(P)  # ties in every coordinate
    if mode == 2:
        P[rng.integers(p)] = P[0]  # a repeated point
    start = None
    if mode == 3:
        start = P[rng.integers(p)].copy()  # eq. (14), second branch at once
    if mode == 4:
        start = rng.normal(size=dim)
    if mode == 5:
        P[rng.integers(p), rng.integers(dim)] = np.inf
    if mode == 6:
        P[rng.integers(p), rng.integers(dim)] = np.nan
    weights = None if trial % 3 else rng.uniform(0.1, 3.0, size=p)
    tol = None if trial % 2 else 1e-12 * 10.0 ** rng.uniform(-3, 12)
    return P, weights, int(rng.integers(0, 40)), start, tol


def test_geometric_median_equals_the_reference():
    rng = np.random.default_rng(7)
    for trial in range(1500):
        P, weights, iterations, start, tol = _case(rng, trial)
        with np.errstate(all="ignore"):
            ours = geometric_median(P, weights, iterations, start, tol)
            reference = geometric_median_reference(P, weights, iterations, start, tol)
        assert same_bits(ours, reference), trial


def test_fwlpso_shape_and_the_early_exit():
    # FWL-PSO's case: 25 elites in 30 dimensions, 25 steps, from the centroid or a point
    rng = np.random.default_rng(11)
    for _ in range(200):
        P = rng.uniform(0.0, 100.0, size=(25, 30))
        for start in (None, P[3].copy(), rng.uniform(0.0, 100.0, size=30)):
            ours = geometric_median(P, None, 25, start, 1e-10)
            assert same_bits(ours, geometric_median_reference(P, None, 25, start, 1e-10))
    P = rng.uniform(size=(5, 4))
    assert same_bits(geometric_median(P, None, 25, P[2], 1e-12), P[2])


def test_other_layouts_take_the_reference():
    rng = np.random.default_rng(3)
    P = np.asfortranarray(rng.normal(size=(20, 6)))
    strided = rng.normal(size=(20, 12))[:, ::2]
    for points in (P, strided, P.tolist()):
        assert same_bits(geometric_median(points), geometric_median_reference(points))
    # a start numpy broadcasts against the points
    assert same_bits(geometric_median(P, start=np.zeros(1)),
                 geometric_median_reference(P, start=np.zeros(1)))


def test_stable_head_equals_the_stable_sort():
    # eq. (11a): FWL-PSO's elite pool, ties (all-inf too) in index order
    rng = np.random.default_rng(5)
    for trial in range(3000):
        n = int(rng.integers(1, 600))
        J = rng.normal(size=n)
        if trial % 4 == 1:
            J = np.round(J * 2)  # many ties
        if trial % 4 == 2:
            J[rng.random(n) < 0.5] = np.inf
        if trial % 4 == 3:
            J[rng.random(n) < 0.3] = rng.choice([0.0, -0.0, np.inf, -np.inf])
        if trial % 50 == 0:
            J[:] = np.inf
        p = int(rng.integers(1, n + 1)) if trial % 2 else min(25, n)
        head = kernel.stable_head(J, p)
        assert np.array_equal(head, np.argsort(J, kind="stable")[:p]), trial
    J = np.array([1.0, np.nan, 0.0])
    assert kernel.stable_head(J, 2).size == 0  # NaN: the caller sorts


def test_fwlpso_attractor_in_one_call_equals_the_reference():
    # fwlpso.fermat_weber_attractor (kernel.elite_median: the elite pool, F_1, Weiszfeld) and
    # the numpy sort + geometric_median, for every pool and start, with ties, inf and NaN costs
    from dataclasses import replace

    from uavbench.algorithms import fwlpso

    rng = np.random.default_rng(13)
    base = fwlpso.Params()
    for trial in range(400):
        n, dim = int(rng.integers(2, 80)), int(rng.integers(1, 40))
        lower, upper = np.zeros(dim), np.full(dim, 100.0)
        Xp = rng.uniform(0.0, 100.0, size=(n, dim))
        Jp = rng.normal(size=n)
        if trial % 5 == 1:
            Jp = np.round(Jp)  # ties
        if trial % 5 == 2:
            Jp[rng.random(n) < 0.6] = np.inf
        if trial % 5 == 3:
            Jp[:] = np.inf
        if trial % 40 == 4:
            Jp[rng.integers(n)] = np.nan  # numpy's sort places it last: the reference path
        if trial % 7 == 0:
            Xp[rng.integers(n)] = Xp[0]  # a repeated elite
        state = fwlpso.State(X=Xp, V=np.zeros_like(Xp), Xp=Xp, Jp=Jp, vmax=upper,
                             lower=lower, upper=upper, best_x=Xp[0], attractor=Xp[0], w=1.0)
        previous = Xp[int(rng.integers(n))].copy() if trial % 3 else rng.uniform(0, 100, dim)
        params = replace(base, population_size=max(n, 2), elite_count=int(rng.integers(1, n + 1)),
                         weiszfeld_iterations=int(rng.integers(0, 30)),
                         elite_pool=("all", "finite")[trial % 2],
                         weiszfeld_start=("centroid", "previous")[(trial // 2) % 2])
        ours = fwlpso.fermat_weber_attractor(params, state, previous)
        reference = fwlpso.fermat_weber_attractor_reference(params, state, previous)
        assert same_bits(ours, reference), trial
