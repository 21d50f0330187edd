"""``algorithms.normal``: numpy's normal and Cauchy numbers and state, drawn compiled."""

from __future__ import annotations

import numpy as np
import pytest
from bits import twin_generators

from uavbench.algorithms import normal as module
from uavbench.algorithms.normal import compiled, normal, standard_cauchy, standard_normal


def test_the_compiled_draws_passed_their_check_here():
    assert compiled()  # else every draw below is numpy's own and the tests prove nothing


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("n", [1, 7, 500, 20_000])  # 20,000: many tail and wedge draws
def test_normal_with_a_location_per_draw_is_numpys(seed, n):
    ours, numpys = twin_generators(seed)
    loc = np.linspace(-1.0, 1.0, n)
    assert np.array_equal(normal(ours, loc, 0.1), numpys.normal(loc, 0.1))
    assert ours.bit_generator.state == numpys.bit_generator.state


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("shape", [1, 500, (300, 7)])
def test_standard_normal_and_cauchy_are_numpys(seed, shape):
    ours, numpys = twin_generators(seed)
    assert np.array_equal(standard_normal(ours, shape), numpys.standard_normal(shape))
    assert np.array_equal(standard_cauchy(ours, shape), numpys.standard_cauchy(shape))
    assert ours.bit_generator.state == numpys.bit_generator.state


def test_without_the_tables_numpy_draws_itself(monkeypatch):
    monkeypatch.setattr(module, "_CHECKED", [False])
    ours, numpys = twin_generators(1)
    loc = np.zeros(5)
    assert np.array_equal(normal(ours, loc, 2.0), numpys.normal(loc, 2.0))
    assert np.array_equal(standard_cauchy(ours, 4), numpys.standard_cauchy(4))
    assert ours.bit_generator.state == numpys.bit_generator.state


def test_other_bit_generators_and_arguments_use_numpy():
    mt = np.random.Generator(np.random.MT19937(3))
    assert np.array_equal(normal(mt, np.ones(3), 0.5),
                          np.random.Generator(np.random.MT19937(3)).normal(np.ones(3), 0.5))
    ours, numpys = twin_generators(0)
    loc = np.ones((2, 2))  # not 1-D: numpy's call
    assert np.array_equal(normal(ours, loc, 0.5), numpys.normal(loc, 0.5))
