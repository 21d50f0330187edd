"""``algorithms.numpy_float``: numpy's float64 sum and clip, compiled, bit for bit."""

from __future__ import annotations

import itertools
import math

import numpy as np
from bits import SPECIAL, same_bits

from uavbench.algorithms.numpy_float import (
    copy_row,
    exp_each,
    np_clip,
    np_maximum,
    np_minimum,
    pairwise_sum,
    stable_argsort,
    vector_sum,
)


def test_vector_sum_is_numpys_sum_for_every_tree_shape():
    rng = np.random.default_rng(0)
    sizes = [*range(0, 300), 511, 512, 513, 1000, 1023, 1024, 1031, 2047, 4096, 4099, 8193,
             20_001]
    for n in sizes:
        for scale in (rng.uniform(-8, 8, n), rng.normal(size=n) * 20):
            a = rng.standard_normal(n) * 10.0 ** scale  # wide magnitudes: order shows
            assert vector_sum(a) == a.sum(), n


def test_special_values_and_signed_zeros():
    for a in (np.array([-0.0]), np.full(9, -0.0), np.full(130, -0.0), np.array([np.inf, 1.0]),
              np.array([np.inf, -np.inf]), np.array([np.nan, 1.0]), np.empty(0)):
        with np.errstate(invalid="ignore"):  # inf - inf
            assert same_bits(vector_sum(a), np.sum(a))
    # the inner pairwise sum keeps -0.0 (numpy adds its identity 0 only outside)
    assert np.signbit(pairwise_sum(np.full(5, -0.0), 0, 5))


def test_a_slice_is_summed_as_numpy_floats_that_slice():
    rng = np.random.default_rng(1)
    a = rng.standard_normal(3000) * 10.0 ** rng.uniform(-8, 8, 3000)
    for start, n in ((0, 3000), (7, 129), (100, 1031), (2999, 1), (5, 0)):
        assert 0.0 + pairwise_sum(a, start, n) == a[start:start + n].sum()


def test_scalar_clip_helpers_match_numpy() -> None:
    for a, b in itertools.product(SPECIAL, repeat=2):
        for mine, ufunc in ((np_maximum, np.maximum), (np_minimum, np.minimum)):
            expected = ufunc(np.full(16, a), np.full(16, b))[0]
            got = mine(a, b)
            assert (np.isnan(got) and np.isnan(expected)) or \
                (got == expected and np.signbit(got) == np.signbit(expected)), (a, b)


def test_clip_matches_numpy_on_special_values() -> None:
    nan = -np.abs(np.float64(np.nan))  # also the negative NaN that inf - inf gives on x86
    values = [*SPECIAL, nan]
    for x, lo, hi in itertools.product(values, repeat=3):
        with np.errstate(invalid="ignore"):
            expected = np.minimum(np.maximum(np.full(16, x), np.full(16, lo)), np.full(16, hi))[0]
        got = np_clip(x, lo, hi)
        assert (np.isnan(got) and np.isnan(expected) or got == expected) and \
            np.signbit(got) == np.signbit(expected), (x, lo, hi)


def test_copy_row_is_numpys_row_assignment_and_touches_nothing_else() -> None:
    rng = np.random.default_rng(3)
    src = rng.standard_normal((6, 30))
    src[2, :4] = [-0.0, np.inf, -np.inf, np.nan]
    for i, j in ((0, 2), (5, 2), (3, 0), (4, 4)):
        ours, numpy = rng.standard_normal((7, 30)), None
        numpy = ours.copy()
        copy_row(ours, i, src, j)
        numpy[i, :] = src[j, :]
        assert np.array_equal(ours.view(np.uint64), numpy.view(np.uint64)), (i, j)
    inside = src.copy()  # within one array, as DE moves its block's trials
    copy_row(inside, 1, inside, 2)
    assert np.array_equal(inside[1].view(np.uint64), src[2].view(np.uint64))
    assert np.array_equal(np.delete(inside, 1, 0), np.delete(src, 1, 0), equal_nan=True)


def test_stable_argsort_is_numpys_stable_argsort():
    rng = np.random.default_rng(11)
    special = [0.0, -0.0, np.inf, -np.inf, np.nan, -np.nan, 1.5, -1.5, 5e-324, -5e-324,
               np.finfo(float).max, -np.finfo(float).max]
    for trial in range(1500):
        n = int(rng.integers(0, 700)) if trial % 3 else int(rng.integers(0, 140))
        kind = trial % 5
        if kind == 0:  # spread over magnitudes and signs
            v = rng.standard_normal(n) * 10.0 ** rng.uniform(-300, 300, n)
        elif kind == 1:  # many ties
            v = rng.integers(-3, 4, n).astype(float)
        elif kind == 2:  # costs: infeasible rows tie at +inf
            v = np.where(rng.random(n) < 0.6, np.inf, rng.random(n) * 1e4)
        elif kind == 3:
            v = rng.choice(special, n)
        else:  # one value: every digit shared, no pass runs
            v = np.full(n, rng.standard_normal())
        got, expected = stable_argsort(v), np.argsort(v, kind="stable")
        assert got.dtype == np.int64 and np.array_equal(got, expected), (trial, n, kind)
    strided = rng.standard_normal(200)[::2]  # a view that is not contiguous
    assert np.array_equal(stable_argsort(strided), np.argsort(strided, kind="stable"))


def test_exp_each_is_the_c_librarys_exp():
    # the roulettes' weights: math.exp item by item (never np.exp, whose last bit is the
    # CPU's: numpy's own SIMD exp where there is AVX-512), no warning on underflow
    rng = np.random.default_rng(13)
    x = np.concatenate([rng.uniform(-800.0, 10.0, 5000), [0.0, -0.0, -np.inf, 1000.0]])
    got = exp_each(x)
    for v, g in zip(x, got, strict=True):
        expected = math.exp(v) if v < 709.0 else math.inf
        assert g == expected, v
    assert got[-2] == 0.0 and got[-1] == math.inf and np.isnan(exp_each(np.array([np.nan]))[0])
    assert exp_each(np.empty(0)).shape == (0,)
