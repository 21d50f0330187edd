"""numpy's float64 rules, compiled: its vector sum and its clip, bit for bit.

``np_clip(x, lo, hi)`` is ``np.minimum(np.maximum(x, lo), hi)`` for one float: a NaN operand
propagates, and a tie (+0 against -0) returns the second operand, the bound. Every kernel
that clips to a box clips through it.

``vector_sum(a)`` is ``a.sum()`` (``np.sum``) for a contiguous 1-D float64 array, bit for bit:
numpy adds its identity 0 to the pairwise sum of the items (numpy/_core/src/umath/
loops_utils.h.src): below 8 items one running sum, up to 128 items eight running sums added
as ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7)) and then the rest, above 128 the sum of
two halves, the first a multiple of 8. The kernels of the optimizers (Weiszfeld's weights,
SHADE's Lehmer means, LL-PSO's level roulette) sum through it; tested against ``np.sum`` in
tests/test_numpy_float.py.

``exp_each(x)`` is exp of each item by the C library's ``exp`` (numba's ``math.exp``), for
the weights that pick an index (LL-PSO's levels, GA's roulette): the readable code and the
compiled loops call it alike. Not ``np.exp``: numpy has a SIMD exp of its own where the CPU
has AVX-512 and calls the C library's elsewhere, and the two need not agree to the last
bit, which can move a roulette's pick from one machine to another.
"""

from __future__ import annotations

import math

import numpy as np

from uavbench.jit import njit


@njit(cache=True)
def _pairwise_block(a, start, n):
    """numpy's pairwise sum of a[start:start + n] for n <= 128: a plain loop below 8 terms,
    8 running sums up to 128 (``pairwise_sum`` in numpy's loops_utils)."""
    if n < 8:
        res = -0.0
        for i in range(start, start + n):
            res += a[i]
        return res
    r0, r1, r2, r3 = a[start], a[start + 1], a[start + 2], a[start + 3]
    r4, r5, r6, r7 = a[start + 4], a[start + 5], a[start + 6], a[start + 7]
    i = 8
    while i < n - n % 8:
        b = start + i
        r0, r1, r2, r3 = r0 + a[b], r1 + a[b + 1], r2 + a[b + 2], r3 + a[b + 3]
        r4, r5, r6, r7 = r4 + a[b + 4], r5 + a[b + 5], r6 + a[b + 6], r7 + a[b + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    for k in range(start + i, start + n):
        res += a[k]
    return res


@njit(cache=True)
def pairwise_sum(a, start, n):
    """numpy's pairwise sum of a[start:start + n]: above 128 terms, the sum of the halves
    (the first a multiple of 8). Without recursion (numba's cache cannot hold a recursive
    function): a post-order walk with explicit stacks."""
    if n <= 128:
        return _pairwise_block(a, start, n)
    starts, sizes = np.empty(256, np.int64), np.empty(256, np.int64)
    split, sums = np.empty(256, np.bool_), np.empty(256)
    starts[0], sizes[0], split[0] = start, n, False
    top, held = 1, 0
    while top > 0:
        top -= 1
        s, m = starts[top], sizes[top]
        if m <= 128:
            sums[held] = _pairwise_block(a, s, m)
            held += 1
        elif split[top]:  # both halves done: left + right
            held -= 1
            sums[held - 1] = sums[held - 1] + sums[held]
        else:
            half = m // 2
            half -= half % 8
            split[top] = True  # revisit after the halves (the left half is popped first)
            starts[top + 1], sizes[top + 1], split[top + 1] = s + half, m - half, False
            starts[top + 2], sizes[top + 2], split[top + 2] = s, half, False
            top += 3
    return sums[0]


@njit(cache=True)
def vector_sum(a):
    """``a.sum()`` of a contiguous 1-D float64 array: numpy's identity 0 plus the pairwise sum."""
    return 0.0 + pairwise_sum(a, 0, a.shape[0])


@njit(cache=True)
def np_maximum(a: float, b: float) -> float:
    """np.maximum(a, b) for one float pair: NaN propagates, a tie returns b (signed zeros)."""
    if a != a:
        return a
    return a if a > b else b


@njit(cache=True)
def np_minimum(a: float, b: float) -> float:
    """np.minimum(a, b) for one float pair: NaN propagates, a tie returns b (signed zeros)."""
    if a != a:
        return a
    return a if a < b else b


@njit(cache=True)
def np_clip(x: float, lo: float, hi: float) -> float:
    """np.minimum(np.maximum(x, lo), hi) for one float (the rules of ``np_maximum`` and
    ``np_minimum``), as selects the compiler can vectorise."""
    y = x if (x != x) | (lo < x) else lo
    return y if (y != y) | (y < hi) else hi


@njit(cache=True, inline="always")
def copy_row(dst, i, src, j):
    """``dst[i, :] = src[j, :]`` without the two row views that numpy's form makes numba
    build in a loop (each view counts a reference twice, atomically: 500 rows of 30 copied
    3.3 against 10.6 us on the 2-core VM)."""
    for d in range(dst.shape[1]):
        dst[i, d] = src[j, d]


RADIX_FROM = 128  # shorter vectors take numba's merge sort (the same order)


@njit(cache=True)
def stable_argsort(values):
    """``np.argsort(values, kind="stable")`` of a float64 vector, by a least-significant-digit
    radix sort: ascending, ties in index order, -0.0 equal to 0.0, NaN last (numpy's order).

    Each cost becomes a 64-bit key that orders as the floats do (the sign bit flipped, or
    every bit of a negative number), then eight stable passes of 8 bits, a digit skipped
    when every key shares it. Unlike a merge sort its branches do not depend on the data:
    500 fresh costs a call take 6-8 us against numba's merge sort's 17-24 (the 2-core VM).
    Below ``RADIX_FROM`` values, numba's merge sort. LL-PSO sorts through it; SHADE's
    populations, left partly in order by its selection, sort faster by merging (x0.97-1.00).
    """
    n = values.shape[0]
    if n < RADIX_FROM:  # the passes' 256 counters would cost more than the sort
        return np.argsort(values, kind="mergesort")
    order = np.arange(n)
    sign = np.uint64(1) << np.uint64(63)
    bits = np.ascontiguousarray(values).view(np.uint64)
    keys = np.empty(n, np.uint64)
    for i in range(n):
        if values[i] != values[i]:  # every NaN one key, after +inf
            keys[i] = np.uint64(0x7FF8000000000000) | sign
        elif values[i] == 0.0:  # -0.0 ties with 0.0
            keys[i] = sign
        elif bits[i] & sign:
            keys[i] = ~bits[i]
        else:
            keys[i] = bits[i] | sign
    counts = np.zeros((8, 256), np.int64)
    for i in range(n):
        for d in range(8):
            counts[d, (keys[i] >> np.uint64(8 * d)) & np.uint64(255)] += 1
    other, other_keys = np.empty(n, np.int64), np.empty(n, np.uint64)
    for d in range(8):
        shift = np.uint64(8 * d)
        if counts[d, (keys[0] >> shift) & np.uint64(255)] == n:
            continue  # every key has this digit: the pass would keep the order
        total = 0
        for b in range(256):  # each digit's first place
            count = counts[d, b]
            counts[d, b] = total
            total += count
        for i in range(n):  # stable: in the order the last pass left
            b = (keys[i] >> shift) & np.uint64(255)
            j = counts[d, b]
            counts[d, b] = j + 1
            other[j], other_keys[j] = order[i], keys[i]
        order, other = other, order
        keys, other_keys = other_keys, keys
    return order


@njit(cache=True)
def exp_each(x: np.ndarray) -> np.ndarray:
    """exp of each item of a 1-D float64 array by the C library (``math.exp``), a new array:
    a vanishing weight is exactly 0, without a warning."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = math.exp(x[i])
    return out
