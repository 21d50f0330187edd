"""The protocol's initial redraws (``experiments.runner.start``) in one compiled loop.

An algorithm whose ``init`` draws only a uniform population in the box (eq. 7,
``base.uniform_in_box``), then a known number of further 64-bit outputs (PSO's uniform
velocities, eq. 8), declares so with ``base.box_redraws``. The runner then draws and prices
population after population here, on the generator's words, until one path is finite, and
calls ``init`` once, on the state the last population began from: the same populations,
costs and generator state as ``init`` and ``evaluate`` once per redraw (tested), without
their Python around every redraw (the protocol's s1 runs redraw up to 47 times).
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.uniform import _box_words, _fill_words
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import cost_swarm


@njit(cache=True)
def box_redraws(words, lower, upper, n, after, attempts, kernel):
    """Up to ``attempts`` populations ``lower + (upper - lower) * U`` (n, D), each followed
    by ``after`` outputs drawn and dropped, priced by ``kernel.cost_swarm`` until one row
    is finite. Returns (every cost priced, in order; the last population; the words after
    its draws; whether it priced) and leaves ``words`` at the last population's start; or
    (no costs, the population, the words, False) and ``words`` as they were, if a
    population held NaN or inf (the caller then redraws as ``init`` and ``evaluate`` would,
    and the problem refuses it)."""
    dim = lower.shape[0]
    costs = np.empty(attempts * n)
    X, dropped, first, start = np.empty((n, dim)), np.empty(after), words.copy(), words.copy()
    for k in range(attempts):
        start[:] = words
        _box_words(X, lower, upper, words)  # uniform_box's pass: the same words and floats
        _fill_words(dropped, words)
        f = costs[k * n:(k + 1) * n]
        if not cost_swarm(X, f, *kernel):
            words[:] = first
            return costs[:0], X, first, False
        finite = False
        for i in range(n):
            if f[i] < np.inf:
                finite = True
                break
        if finite:
            break
    end = words.copy()
    words[:] = start  # init draws the last population again
    return costs[:(k + 1) * n], X, end, True
