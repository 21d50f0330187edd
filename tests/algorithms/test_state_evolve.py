"""``algorithms.base.evolve``: the states' fast ``dataclasses.replace``."""

from dataclasses import replace

import numpy as np
import pytest

from uavbench.algorithms import ALGORITHMS
from uavbench.algorithms.base import evolve
from uavbench.experiments.runner import Budget, with_horizon


@pytest.mark.parametrize("key", ["pso", "de", "ga", "llso", "tpcso", "acvdepso", "lshade"])
def test_evolve_builds_what_replace_builds(key):
    algorithm = ALGORITHMS[key]
    params = with_horizon(replace(algorithm.Params(), population_size=200), Budget())
    state, _ = algorithm.init(params, np.zeros(3), np.ones(3), np.random.default_rng(0))
    fast = evolve(state, iteration=7, best_f=1.5)
    slow = replace(state, iteration=7, best_f=1.5)
    assert type(fast) is type(slow)
    assert fast.iteration == 7 and fast.best_f == 1.5
    assert state.iteration == 0  # the original is untouched
    for name in state.__dataclass_fields__:
        a, b = getattr(fast, name), getattr(slow, name)
        assert a is b or (isinstance(a, np.ndarray) and np.array_equal(a, b)) or a == b, name


def test_evolve_refuses_an_unknown_field():
    state, _ = ALGORITHMS["pso"].init(ALGORITHMS["pso"].Params(population_size=4), np.zeros(2),
                                      np.ones(2), np.random.default_rng(0))
    with pytest.raises(TypeError, match="no field"):
        evolve(state, velocity=1)
    with pytest.raises(AttributeError):
        state.iteration = 3  # still frozen
