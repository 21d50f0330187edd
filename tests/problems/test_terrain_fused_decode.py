"""The fused spherical decoder equals the numpy reference; the azimuth conventions."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavbench.problems import build_problem
from uavbench.problems.terrain.scenario import read_config


@pytest.mark.parametrize("azimuth", ["reference", "heading"])
def test_fused_spherical_paths_equal_the_numpy_decoder(azimuth):
    fields = {**read_config("e3"), "encoding": "spherical", "azimuth": azimuth}
    fast = build_problem({**fields, "backend": "numba"})
    slow = build_problem({**fields, "backend": "numpy"})
    lower, upper = fast.bounds
    rng = np.random.default_rng(0)
    X = lower + (upper - lower) * rng.uniform(-0.2, 1.2, size=(300, fast.dim))  # clips too
    for a, b in zip(fast.paths(X), slow.paths(X), strict=True):
        assert np.allclose(a, b, rtol=1e-12, atol=1e-9)
    f, g = fast.evaluate(X), slow.evaluate(X)
    assert np.array_equal(np.isinf(f), np.isinf(g))
    assert np.allclose(f[np.isfinite(f)], g[np.isfinite(g)], rtol=1e-9)


def test_heading_azimuth_points_the_window_at_the_goal():
    for azimuth, towards in (("heading", True), ("reference", False)):
        problem = build_problem({**read_config("e3"), "encoding": "spherical",
                                 "azimuth": azimuth})
        lower, upper = problem.bounds
        x = np.tile([problem.encoding.r_max, 0.0, problem.encoding.phi0], 10)
        x = np.clip(x, lower, upper)
        path = problem.decode(x)
        start, end = problem.scenario.start[:2], problem.scenario.end[:2]
        step = path[1, :2] - start
        cosine = step @ (end - start) / (np.linalg.norm(step) * np.linalg.norm(end - start))
        assert (cosine > math.cos(math.radians(1))) == towards


def test_unknown_azimuth_is_refused():
    with pytest.raises(ValueError, match="azimuth"):
        build_problem({**read_config("e1"), "azimuth": "north"})
