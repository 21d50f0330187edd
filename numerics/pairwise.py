"""numpy's pairwise summation, compiled: ``pairwise_sum(a)`` is ``np.sum(a)``.

numpy sums a contiguous float64 array in blocks of up to 128 terms with 8 accumulators
combined ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)), and splits a longer range into
halves (the first a multiple of 8) summed apart and added. A compiled step that must give
numpy's numbers where numpy sums (L-SHADE's weights and Lehmer means, the Weiszfeld step's
weights, TPCSO's means) calls this; ``sums_agree`` compares it with ``np.sum`` once per
process, and on a mismatch (a future numpy) its callers take numpy's path.
"""

from __future__ import annotations

import warnings

import numpy as np
from numba import njit

BLOCK = 128             # numpy's pairwise summation: blocks of up to 128, 8 accumulators
_SUMS: list[bool] = []  # the self-check's verdict, once per process


@njit(cache=True)
def _block(a: np.ndarray, start: int, n: int) -> float:
    """numpy's pairwise sum of a block a[start:start + n], n <= 128: under 8 terms one by
    one; else 8 accumulators combined ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)),
    then the rest one by one."""
    if n < 8:
        total = 0.0
        for i in range(start, start + n):
            total += a[i]
        return total
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - n % 8:
        j = start + i
        r0 += a[j]
        r1 += a[j + 1]
        r2 += a[j + 2]
        r3 += a[j + 3]
        r4 += a[j + 4]
        r5 += a[j + 5]
        r6 += a[j + 6]
        r7 += a[j + 7]
        i += 8
    total = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        total += a[start + i]
        i += 1
    return total


@njit(cache=True)
def pairwise_sum(a: np.ndarray) -> float:
    """``np.sum(a)`` of a contiguous float64 (n,) array: 0 + numpy's pairwise sum, which
    splits a range over 128 into halves (the first a multiple of 8) summed apart and added.
    The halving tree is walked with a stack of its own (numba's cache cannot reload a
    recursive function)."""
    n = a.shape[0]
    if n <= BLOCK:
        return 0.0 + _block(a, 0, n)
    starts, sizes = np.empty(64, np.int64), np.empty(64, np.int64)
    left, waiting = np.empty(64), np.zeros(64, np.bool_)  # a node's left half, summed
    top, starts[0], sizes[0] = 0, 0, n
    while True:
        if sizes[top] > BLOCK:  # descend into the left half
            half = sizes[top] // 2
            half -= half % 8
            top += 1
            starts[top], sizes[top], waiting[top] = starts[top - 1], half, False
            continue
        value = _block(a, starts[top], sizes[top])
        top -= 1
        while top >= 0 and waiting[top]:  # both halves summed: left + right
            value = left[top] + value
            top -= 1
        if top < 0:
            return 0.0 + value
        # the left half summed: keep it, descend into the right half
        left[top], waiting[top] = value, True
        half = sizes[top] // 2
        half -= half % 8
        top += 1
        starts[top], sizes[top], waiting[top] = starts[top - 1] + half, sizes[top - 1] - half, \
            False


def sums_agree() -> bool:
    """Whether ``pairwise_sum`` is ``np.sum`` here, on arrays of 0 to 300 terms and a few
    longer ones of spread magnitudes: checked once per process; False with one warning
    line on a mismatch (callers then take numpy's path)."""
    if not _SUMS:
        rng = np.random.default_rng(20261225)
        same = True
        for n in [*range(301), 517, 1031, 2048]:
            a = rng.standard_normal(n) * 10.0 ** rng.uniform(-8.0, 8.0, n)
            same = same and pairwise_sum(a) == np.sum(a)
        if not same:
            warnings.warn("uavbench: numpy's np.sum is not the pairwise sum the compiled "
                          "steps reproduce on this install; the steps that sum take numpy's "
                          "path", RuntimeWarning, stacklevel=2)
        _SUMS.append(same)
    return _SUMS[0]
