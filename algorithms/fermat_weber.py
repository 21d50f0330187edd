"""The Fermat-Weber location (geometric median) by Weiszfeld's iteration, eqs. (1)-(4), (13)-(14).

Weiszfeld, Tohoku Math. J. 43 (1937) 355-386; used by FWL-PSO (Nguyen, Kwok, Ha, ASOC 2024, §2.1).
"""

from __future__ import annotations

import math

import numpy as np

from uavbench.algorithms.base import swarm_kernels


def geometric_median(points: np.ndarray, weights: np.ndarray | None = None,
                     iterations: int = 25, start: np.ndarray | None = None,
                     tol: float | None = None) -> np.ndarray:
    """Approximate argmin_Y sum_i eta_i ||X_i - Y||_2 (eq. 1) by ``iterations`` Weiszfeld steps.

    ``points`` is (p, D), ``weights`` (p,) positive (eta_i = 1 when None). With ``start=None``
    the iteration starts at the weighted centroid. When the estimate coincides with a point
    (distance <= ``tol``), eq. (14)'s second branch applies: that point is returned, since
    every point is a fixed point of the iteration. ``tol`` defaults to 1e-12 times the
    points' spread (docs/fidelity.md §F2). Compiled where kernels are on, the same numbers.
    """
    P, eta, tol = _checked(points, weights, iterations, tol)
    kernel = swarm_kernels()
    if kernel is not None and (start is None or np.shape(start) == (P.shape[1],)) \
            and kernel.weiszfeld_agrees(weiszfeld_numpy):
        # the same steps compiled (``swarm_kernel.weiszfeld``: numpy's sums, in its order)
        F = np.zeros(P.shape[1]) if start is None else np.asarray(start, dtype=np.float64)
        return kernel.weiszfeld(np.ascontiguousarray(P), np.ascontiguousarray(eta),
                                np.ascontiguousarray(F), start is None, int(iterations),
                                float(tol))
    return weiszfeld_numpy(P, eta, iterations, start, tol)


def weiszfeld_numpy(P: np.ndarray, eta: np.ndarray, iterations: int, start: np.ndarray | None,
                    tol: float) -> np.ndarray:
    """``geometric_median``'s numpy path on checked (p, D) points and (p,) weights."""
    # F_1: the weighted centroid, the standard Weiszfeld start (docs/fidelity.md §F1)
    F = weighted_rows(eta, P) / eta.sum() if start is None else \
        np.asarray(start, dtype=np.float64).copy()
    for _ in range(iterations):
        diff = P - F
        d = np.sqrt(np.einsum("ij,ij->i", diff, diff))
        if d.min() <= tol:  # eq. (14), second branch: F_j coincides with a point
            return P[int(np.argmax(d <= tol))].copy()
        # eq. (14), first branch: F_{j+1} = (sum eta_i X_i / d_i) / (sum eta_i / d_i)
        inv = eta / d
        F = weighted_rows(inv, P) / inv.sum()
    return F


def weighted_rows(w: np.ndarray, P: np.ndarray) -> np.ndarray:
    """sum_i w_i P_i for (p,) weights and (p, D) points: the rows added in order,
    w_0 P_0 + w_1 P_1 + ..., each product rounded before its sum. The same numbers on every
    machine: numpy's ``w @ P`` hands the sum to BLAS, whose kernels add in an order of their
    own for each CPU (OpenBLAS's Haswell and SkylakeX dgemv differ in the last bits, and so
    did FWL-PSO's runs on an AMD and an Intel machine). ``np.add.accumulate`` along the rows
    is that running sum by definition (each partial sum is the last plus the next row)."""
    return np.add.accumulate(w[:, None] * P, axis=0)[-1]


def euclidean_norm(v: np.ndarray) -> float:
    """||v||_2 as the correctly rounded sum of the rounded squares, then its square root: the
    same on every machine (``np.linalg.norm`` of a vector is BLAS's ddot, whose order is the
    CPU's kernel's)."""
    return math.sqrt(math.fsum(np.square(np.ravel(v))))


def _checked(points: np.ndarray, weights: np.ndarray | None, iterations: int,
             tol: float | None) -> tuple[np.ndarray, np.ndarray, float]:
    """The (p, D) points, the (p,) weights and the tolerance, or ValueError."""
    P = np.asarray(points, dtype=np.float64)
    if P.ndim != 2 or P.shape[0] == 0:
        raise ValueError(f"geometric_median: points must be a non-empty (p, D) array, "
                         f"got {P.shape}")
    eta = np.ones(P.shape[0]) if weights is None else np.asarray(weights, dtype=np.float64)
    if weights is not None and (eta.shape != (P.shape[0],) or np.any(eta <= 0)):
        raise ValueError("geometric_median: weights must be positive, one per point")
    if iterations < 0:
        raise ValueError(f"geometric_median: iterations must be >= 0, got {iterations}")
    if tol is None:
        spread = euclidean_norm(P.max(axis=0) - P.min(axis=0))
        tol = 1e-12 * max(spread, 1e-300)
    return P, eta, tol
