"""Bit-for-bit equality, shared by the tests of the compiled kernels against their references."""

from __future__ import annotations

import numpy as np

# the float64 values where numpy's and a loop's rules part first (signed zeros, NaN, extremes)
SPECIAL = [-np.inf, -1e308, -1.0, -0.0, 0.0, 5e-324, 1.0, 1e308, np.inf, np.nan]


def same_bits(a, b) -> bool:
    """Equal dtypes, shapes and values, NaN where NaN and the same sign bits (+0 is not -0)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind != "f":
        return bool(np.array_equal(a, b))
    return bool(np.array_equal(a, b, equal_nan=True)
                and np.array_equal(np.signbit(a), np.signbit(b)))
