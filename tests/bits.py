"""Bit-for-bit equality of arrays (signed zeros and NaN included), for the operator tests."""

from __future__ import annotations

import numpy as np


def same_bits(a, b) -> bool:
    """Equal dtypes, shapes and values, NaN where NaN and the same sign bits (+0 is not -0)."""
    a, b = np.asarray(a), np.asarray(b)
    if a.dtype != b.dtype or a.shape != b.shape:
        return False
    if a.dtype.kind != "f":
        return bool(np.array_equal(a, b))
    return bool(np.array_equal(a, b, equal_nan=True)
                and np.array_equal(np.signbit(a), np.signbit(b)))
