"""The LL-PSO generation of ``algorithms/llso.py`` as one compiled pass over the learners.

``level_move`` does what ``llso.move_reference`` does with a dozen swarm-wide numpy calls
and their temporaries: map the six raw exemplar draws to ranks (``llso.exemplar_ranks``,
docs/fidelity.md §L2 step 3), look the learners and their exemplars up in the sorted order,
and apply the learning rule and the box (docs/fidelity.md §L2, step 4), row by row.
``learn_row`` is that rule for one row; TPCSO's loser update has the same form
(``algorithms/tpcso_kernel.py``, docs/fidelity.md §T2) and shares it.

Bit-identical to the numpy code: the same float operations in the same order (numpy's
``w * R1 * v + R2 * (x1 - x) + phi * R3 * (x2 - x)`` is ``((w r1) v + r2 (x1 - x))
+ (phi r3)(x2 - x)``, no fused multiply-add), and numpy's clip ``np.minimum(np.maximum(x,
lo), hi)`` as numpy's SIMD loops compute it: a NaN operand propagates, a tie (+0 against -0)
returns the second operand. The random numbers are drawn by the caller, in numpy.
Tested bit for bit against the numpy reference (tests/test_llso_kernel.py).
"""

from __future__ import annotations

import math
import threading

import numpy as np
from numba import njit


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
def learn_row(X, V, i, E1, e1, E2, e2, R, j, w, phi, lower, upper, Vn, Xn):
    """Row j of (Vn, Xn): particle i learns from E1[e1] and E2[e2] (docs/fidelity.md §L2, §T2).

    v <- (w r1) o v + r2 o (x_e1 - x) + (phi r3) o (x_e2 - x); x <- clip(x + v, lower, upper)
    """
    for d in range(X.shape[1]):
        x = X[i, d]
        v = (w * R[0, j, d]) * V[i, d] + R[1, j, d] * (E1[e1, d] - x)
        v = v + (phi * R[2, j, d]) * (E2[e2, d] - x)
        Vn[j, d] = v
        Xn[j, d] = np_minimum(np_maximum(x + v, lower[d]), upper[d])


@njit(cache=True)
def exemplar_pair(j, size, nl, q1, q2, l1, l2, m1, m2):
    """``llso.exemplar_ranks`` for the j-th learner (rank size + j): its (k1, k2)."""
    level = min((size + j) // size, nl - 1) + 1
    if level == 2:  # two distinct members of L_1, the lower rank first
        b = q2[j] + (1 if q2[j] >= q1[j] else 0)
        return min(q1[j], b), max(q1[j], b)
    # two distinct better levels a < b, one of the LS members of each
    b = l2[j] + (1 if l2[j] >= l1[j] else 0)
    return min(l1[j], b) * size + m1[j], max(l1[j], b) * size + m2[j]


@njit(cache=True)
def level_move(X, V, order, size, nl, q1, q2, l1, l2, m1, m2, R, w, phi, lower, upper):
    """Levels NL..2 of one generation (docs/fidelity.md §L2-§L3): (members, Vn, Xn).

    ``order`` is the stable ascending order of the costs, LS = ``size``; q1..m2 are the raw
    draws of ``llso.exemplar_ranks`` and R the (3, N - LS, D) matrices r1, r2, r3.
    """
    n, dim = X.shape
    m = n - size
    members = np.empty(m, dtype=np.int64)
    Vn, Xn = np.empty((m, dim)), np.empty((m, dim))
    for j in range(m):
        k1, k2 = exemplar_pair(j, size, nl, q1, q2, l1, l2, m1, m2)
        i = order[size + j]
        members[j] = i
        learn_row(X, V, i, X, order[k1], X, order[k2], R, j, w, phi, lower, upper, Vn, Xn)
    return members, Vn, Xn


@njit(cache=True)
def absorb(X, V, J, rows, Xr, Vr, Jr):
    """Copies of (X, V, J) with rows ``rows`` replaced by (Xr, Vr, Jr) (the tell's scatter)."""
    P, Q, F = X.copy(), V.copy(), J.copy()
    for j in range(rows.shape[0]):
        i = rows[j]
        P[i, :] = Xr[j, :]
        Q[i, :] = Vr[j, :]
        F[i] = Jr[j]
    return P, Q, F


_SCRATCH = threading.local()


def uniforms(rng: np.random.Generator, shape: tuple[int, ...]) -> np.ndarray:
    """``rng.random(shape)`` drawn into a reused buffer: the same numbers as a fresh array,
    without its allocation; valid until the next call in this thread."""
    count = math.prod(shape)
    buffer = getattr(_SCRATCH, "buffer", None)
    if buffer is None or buffer.shape[0] < count:
        buffer = _SCRATCH.buffer = np.empty(count)
    return rng.random(out=buffer[:count].reshape(shape))
