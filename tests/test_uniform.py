"""``algorithms.uniform``: numpy's ``Generator.random`` numbers and state, computed faster."""

from __future__ import annotations

import numpy as np
import pytest
from bits import twin_generators

from uavbench.algorithms.uniform import (
    SMALL,
    integers,
    integers_below,
    permutation,
    stream,
    uniform,
    uniform_box,
    words_between,
)


@pytest.mark.parametrize("shape", [SMALL, SMALL + 1, SMALL + 2, SMALL + 3, (500, 30),
                                   (2, 500, 30), (7, 1001), 100_003, 5, (0, 30)])
@pytest.mark.parametrize("seed", [0, 1, 2**63 - 1])
def test_the_same_numbers_and_the_same_state_as_numpy(seed, shape):
    ours, numpy = np.random.default_rng(seed), np.random.default_rng(seed)
    ours.standard_normal(3), numpy.standard_normal(3)  # not at the stream's start
    ours.integers(0, 7, 5), numpy.integers(0, 7, 5)  # a buffered 32-bit draw pending
    x, y = uniform(ours, shape), numpy.random(shape)
    assert x.dtype == np.float64 and x.shape == y.shape and x.flags.c_contiguous
    assert np.array_equal(x, y)
    assert ours.bit_generator.state == numpy.bit_generator.state
    assert ours.integers(0, 2**40) == numpy.integers(0, 2**40)  # and they go on in step


def test_other_bit_generators_use_numpy_itself():
    ours = np.random.Generator(np.random.MT19937(4))
    numpy = np.random.Generator(np.random.MT19937(4))
    assert np.array_equal(uniform(ours, (3000,)), numpy.random(3000))
    assert ours.random() == numpy.random()


def test_a_run_of_the_suite_draws_what_numpy_draws():
    from uavbench.experiments.seeding import run_rng

    ours, numpy = run_rng(3, "pso", "s1"), run_rng(3, "pso", "s1")
    for _ in range(4):
        assert np.array_equal(uniform(ours, (2, 500, 30)), numpy.random((2, 500, 30)))


@pytest.mark.parametrize(("low", "high"), [(0.2, 0.8), (-0.4, 1.4), (1.0, 1.0), (-3, 7)])
def test_uniform_between_is_numpys_uniform(low, high):
    from uavbench.algorithms.uniform import uniform_between

    ours, numpy = np.random.default_rng(11), np.random.default_rng(11)
    for shape in ((500, 30), (250, 30), 10):
        assert np.array_equal(uniform_between(ours, low, high, shape),
                              numpy.uniform(low, high, shape))
    assert ours.bit_generator.state == numpy.bit_generator.state


@pytest.mark.parametrize("n", [1, 68, 69, 500, 2001])
@pytest.mark.parametrize("seed", [0, 5])
def test_uniform_box_is_numpys_scaled_draw_with_the_same_state(seed, n):
    rng = np.random.default_rng(seed)
    lower = rng.uniform(-50, 50, 30)
    upper = lower + rng.uniform(0, 80, 30)
    upper[3], lower[7], upper[7], lower[9], upper[9] = lower[3], -0.0, 0.0, -2.5, -0.0
    ours, numpy = np.random.default_rng(seed + 9), np.random.default_rng(seed + 9)
    for low, high in ((lower, upper), (-upper, -lower)):
        x = uniform_box(ours, low, high, n)
        y = low + (high - low) * numpy.random((n, 30))
        assert x.shape == (n, 30) and x.dtype == np.float64
        assert np.array_equal(x, y) and np.array_equal(np.signbit(x), np.signbit(y))
    assert ours.bit_generator.state == numpy.bit_generator.state


def test_uniform_box_takes_numpy_for_other_generators_and_dtypes():
    lower, upper = np.zeros(30), np.arange(1.0, 31.0)
    ours = np.random.Generator(np.random.MT19937(4))
    numpy = np.random.Generator(np.random.MT19937(4))
    assert np.array_equal(uniform_box(ours, lower, upper, 200),
                          lower + (upper - lower) * numpy.random((200, 30)))
    low32, high32 = lower.astype(np.float32), upper.astype(np.float32)
    ours, numpy = np.random.default_rng(2), np.random.default_rng(2)
    x = uniform_box(ours, low32, high32, 200)
    assert np.array_equal(x, low32 + (high32 - low32) * numpy.random((200, 30)))


def test_the_state_is_read_in_place_for_numpys_pcg64():
    from uavbench.algorithms.uniform import _state_words

    rng = np.random.default_rng(8)
    words = _state_words(rng.bit_generator)
    assert words is not None  # the fast path is on for every run's generator
    state = rng.bit_generator.state["state"]
    assert (int(words[1]) << 64) | int(words[0]) == state["state"]
    rng.random(3)  # numpy's own draws move the same memory
    assert (int(words[1]) << 64) | int(words[0]) == rng.bit_generator.state["state"]["state"]
    # and so does setting the state through the dict: the fast path follows it
    rng.bit_generator.state = np.random.default_rng(99).bit_generator.state
    assert np.array_equal(uniform(rng, (500, 30)), np.random.default_rng(99).random((500, 30)))


def test_without_the_in_place_state_the_state_dict_gives_the_same(monkeypatch):
    from uavbench.algorithms import uniform as module

    monkeypatch.setattr(module, "_state_words", lambda bit_generator: None)
    ours, numpy = np.random.default_rng(21), np.random.default_rng(21)
    assert np.array_equal(module.uniform(ours, (500, 30)), numpy.random((500, 30)))
    assert ours.bit_generator.state == numpy.bit_generator.state


@pytest.mark.parametrize("draws", [0, 1, 7, 30_000])
def test_words_between_counts_the_doubles_drawn(draws):
    rng = np.random.default_rng(draws)
    before = rng.bit_generator.state
    rng.random(draws)
    assert words_between(before, rng.bit_generator.state) == draws


def test_words_between_inverts_numpys_advance():
    bit_generator = np.random.PCG64(3)
    before = bit_generator.state
    steps = (1 << 90) + 12345  # far beyond any run: every bit of the distance is tried
    bit_generator.advance(steps)
    assert words_between(before, bit_generator.state) == steps


def test_words_between_refuses_two_streams_and_other_generators():
    one, two = np.random.PCG64(1).state, np.random.PCG64(2).state
    with pytest.raises(ValueError, match="different streams"):
        words_between(one, two)
    with pytest.raises(ValueError, match="PCG64's"):
        words_between(np.random.MT19937(1).state, one)



@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("high", [1, 2, 7, 30, 499, 2**31 + 12345, 2**32 - 1])
@pytest.mark.parametrize("size", [0, 1, 5, 500])
def test_integers_are_numpys_integers_with_the_same_state(seed, high, size):
    ours, numpys = twin_generators(seed)
    drawn = integers(ours, high, size)
    assert drawn.dtype == np.int64
    assert np.array_equal(drawn, numpys.integers(0, high, size=size))
    assert ours.bit_generator.state == numpys.bit_generator.state  # the 32-bit cache too


@pytest.mark.parametrize("seed", range(6))
def test_integers_below_are_numpys_with_an_array_of_highs(seed):
    ours, numpys = twin_generators(seed)
    highs = np.random.default_rng(100 + seed).integers(1, 40, size=7 * seed + 1)
    assert np.array_equal(integers_below(ours, highs), numpys.integers(0, highs))
    assert ours.bit_generator.state == numpys.bit_generator.state


def test_integers_outside_the_compiled_range_are_numpys_own():
    ours, numpys = twin_generators(1)
    assert np.array_equal(integers(ours, 2**40, 9), numpys.integers(0, 2**40, size=9))
    assert ours.bit_generator.state == numpys.bit_generator.state
    with pytest.raises(ValueError):
        integers(ours, 0, 3)  # numpy's own error for high <= low
    mt = np.random.Generator(np.random.MT19937(5))
    assert stream(mt) is None
    assert np.array_equal(integers(mt, 10, 4),
                          np.random.Generator(np.random.MT19937(5)).integers(0, 10, size=4))


def test_the_stream_buffer_is_numpys_32_bit_cache():
    rng = np.random.default_rng(3)
    words, buffer = stream(rng)
    rng.integers(0, 5, size=1)  # one 32-bit draw: the upper half of a 64-bit output is kept
    state = rng.bit_generator.state
    assert (int(buffer[0]), int(buffer[1])) == (state["has_uint32"], state["uinteger"]) == \
        (1, state["uinteger"])
    assert ((int(words[1]) << 64) | int(words[0])) == state["state"]["state"]


@pytest.mark.parametrize("seed", range(4))
@pytest.mark.parametrize("x", [0, 1, 2, 250, np.arange(7, 40), np.array([5, 3, 9, 1]),
                               np.arange(1000)[::3]])
def test_permutation_is_numpys_permutation_with_the_same_state(seed, x):
    ours, numpys = twin_generators(seed)
    drawn = permutation(ours, x)
    expected = numpys.permutation(x)
    assert drawn.dtype == expected.dtype and np.array_equal(drawn, expected)
    assert ours.bit_generator.state == numpys.bit_generator.state
    if not np.isscalar(x):
        assert drawn is not x  # a copy, as numpy's
