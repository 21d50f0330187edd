"""``algorithms.uniform``: numpy's ``Generator.random`` numbers and state, computed faster."""

from __future__ import annotations

import numpy as np
import pytest

from uavbench.algorithms.uniform import SMALL, uniform, words_between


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
