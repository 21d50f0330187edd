"""``kernel.unowned``: views that count no references show the same memory, and only where
numba can prove the array C-contiguous; the kernels that price through them give the same
costs for any layout of their input."""

from __future__ import annotations

import numpy as np
from numba import njit

from uavbench.experiments.bench.cost import DETOUR, E_SCALE, swarms
from uavbench.problems import build_problem
from uavbench.problems.terrain.kernel import cost_swarm, row_kernel, unowned
from uavbench.problems.terrain.scenario import read_config


@njit
def _write_through(a, value):
    v = unowned(a)
    v[1:][0] = value  # a slice of the view, then an element: the caller's memory
    return v.sum()


@njit
def _second(a):
    return unowned(a)[1]


def test_an_unowned_view_writes_and_reads_the_callers_memory():
    a = np.zeros(5)
    total = _write_through(a, 7.0)
    assert a[1] == 7.0 and total == 7.0
    b = np.arange(12.0).reshape(3, 4)
    assert _write_through(b, 2.5) == b.sum() and np.array_equal(b[1], [2.5] * 4)


def test_a_strided_array_is_left_as_it_is_not_read_as_contiguous():
    a = np.arange(10.0)
    assert _second(a[::2]) == 2.0  # a view of contiguous memory would read a[1] = 1.0
    assert _second(a) == 1.0


def test_the_cost_of_a_strided_or_fortran_ordered_swarm_is_that_of_its_copy():
    problem = build_problem(read_config("e1"))
    kernel = row_kernel(problem)
    detour = DETOUR * [E_SCALE, E_SCALE, 1.0]
    wide = swarms(problem, detour, 400, np.random.default_rng(3))["near"]
    priced = problem.evaluate(wide)
    assert np.isfinite(priced).sum() > 100  # near a feasible detour: most rows cost little
    for X in (wide[::2], np.asfortranarray(wide[:200])):
        f, g = np.empty(X.shape[0]), np.empty(X.shape[0])
        assert cost_swarm(X, f, *kernel) and cost_swarm(np.ascontiguousarray(X), g, *kernel)
        assert np.array_equal(f, g)
    # the strided swarm's costs are not those of the memory it starts from
    assert not np.array_equal(priced[::2], priced[:200])
