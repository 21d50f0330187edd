"""The terrain kernels' argument types: one numba type per argument whatever the DEM's dtype,
so the cost and every fused loop compile once for float32 and float64 maps alike."""

import numba
import numpy as np
import pytest

from uavbench.problems import build_problem
from uavbench.problems.terrain.kernel import compact_dem, dem_pair, kernel_dem
from uavbench.problems.terrain.problem import TerrainProblem
from uavbench.problems.terrain.scenario import read_config


def test_a_float32_and_a_float64_dem_are_one_compiled_type():
    exact = np.array([[1.5, 250.25], [0.0, -3.0]])           # float32 exactly
    inexact = exact + np.array([[0.0, 0.0], [0.1, 0.0]])      # 0.1 has no float32 twin
    narrow, wide = kernel_dem(exact), kernel_dem(inexact)
    assert compact_dem(exact).dtype == np.float32 and compact_dem(inexact).dtype == np.float64
    assert numba.typeof(narrow) == numba.typeof(wide)
    assert narrow[0].size and not narrow[1].size and wide[1].size and not wide[0].size
    assert np.array_equal(narrow[0], exact) and np.array_equal(wide[1], inexact)
    assert exact.flags.writeable and inexact.flags.writeable  # the caller's arrays untouched
    with pytest.raises(ValueError, match="float32 or float64"):
        dem_pair(np.zeros((2, 2), dtype=np.int64))


def test_problems_on_float32_and_float64_maps_pass_the_fused_loops_one_type():
    embedded = build_problem(read_config("e1"))                       # float32 heights
    generated = TerrainProblem(embedded.scenario, embedded.dem + 0.1)  # float64 heights
    args = [p.row_kernel()[1] for p in (embedded, generated)]
    assert [a[9][0].size > 0 for a in args] == [True, False]
    assert numba.typeof(args[0]) == numba.typeof(args[1])
