"""The protocol's initial redraws (``experiments.runner.start``) in one compiled loop.

An algorithm whose ``init`` draws only a uniform population in the box (eq. 7,
``base.uniform_in_box``), then a known number of further 64-bit outputs (PSO's uniform
velocities, eq. 8) and a permutation of a known size (TPCSO's halves), declares so with
``base.box_redraws``. The runner then draws and prices population after population here,
on the generator's words, until one path is finite, and calls ``init`` once, on the state
the last population began from: the same populations, costs and generator state as
``init`` and ``evaluate`` once per redraw (tested), without their Python around every
redraw (the protocol's s1 runs redraw up to 47 times).
"""

from __future__ import annotations

import numpy as np

from uavbench.algorithms.uniform import _box_words, _fill_words, shuffle_kernel
from uavbench.jit import njit
from uavbench.problems.terrain.kernel import cost_swarm


@njit(cache=True)
def box_redraws(words, buffer, lower, upper, n, after, shuffled, attempts, kernel):
    """Up to ``attempts`` populations ``lower + (upper - lower) * U`` (n, D), each followed
    by ``after`` outputs and a permutation of ``shuffled`` items (``uniform.permutation``;
    0: none) drawn and dropped, priced by ``kernel.cost_swarm`` until one row is finite.
    Returns (every cost priced, in order; the last population; the words and the 32-bit
    buffer after its draws; whether it priced) and leaves ``words`` and ``buffer`` at the
    last population's start; or (no costs, the population, the words, the buffer, False)
    and both as they were, if a population held NaN or inf (the caller then redraws as
    ``init`` and ``evaluate`` would, and the problem refuses it)."""
    dim = lower.shape[0]
    costs = np.empty(min(attempts, 8) * n)  # doubled as needed: memory follows the redraws made
    X, dropped, items = np.empty((n, dim)), np.empty(after), np.empty(shuffled, np.int64)
    first, first_buffer = words.copy(), buffer.copy()
    start, start_buffer = words.copy(), buffer.copy()
    for k in range(attempts):
        start[:], start_buffer[:] = words, buffer
        if (k + 1) * n > costs.shape[0]:
            grown = np.empty(min(attempts, 2 * (k + 1)) * n)
            grown[:k * n] = costs[:k * n]
            costs = grown
        _box_words(X, lower, upper, words)  # uniform_box's pass: the same words and floats
        _fill_words(dropped, words)
        if shuffled:
            for i in range(shuffled):
                items[i] = i
            shuffle_kernel(items, words, buffer)
        f = costs[k * n:(k + 1) * n]
        if not cost_swarm(X, f, *kernel):
            words[:], buffer[:] = first, first_buffer
            return costs[:0], X, first, first_buffer, False
        finite = False
        for i in range(n):
            if f[i] < np.inf:
                finite = True
                break
        if finite:
            break
    end, end_buffer = words.copy(), buffer.copy()
    words[:], buffer[:] = start, start_buffer  # init draws the last population again
    return costs[:(k + 1) * n], X, end, end_buffer, True
