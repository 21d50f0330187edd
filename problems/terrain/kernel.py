"""The fused numba kernel of the single-UAV cost: both variants, one pass per path.

Same numbers as the numpy reference (``problems.terrain.cost``; tested to 1e-9 relative, +inf
exactly), computed in float64 in one loop over the (N, K+2) path arrays with the DEM lookup
fused in. Single-threaded on purpose (no ``prange``): runs are parallelised across processes.

Three exact shortcuts keep it fast:

- a threshold test (45 degrees by default) needs no arctangent when the angle is clearly below it:
  atan2(c, d) < T when d > 0 and c < d tan(T) (with a 1e-9 relative margin, so a borderline
  case always takes the exact path the reference takes);
- a threat whose centre is farther than the danger distance from a segment's bounding box
  (again with a margin) adds nothing, and needs no point-to-segment distance;
- ``full=False`` (``evaluate``) stops a path at its first infinite term of non-zero weight,
  since its cost is +inf whatever follows; ``full=True`` (``terms``) computes every term.

The output ``out`` is (N, 5): cost, then the variant's four terms in order. The compiled
functions take the DEM as a pair (float32, float64), one of them empty (``dem_pair``): one
numba type, so each is compiled once whichever dtype holds the map.
"""

from __future__ import annotations

import math
import weakref

import numpy as np
from numba import njit

from uavbench.problems.terrain.cost import PaperCostParams, SpsoCostParams

INF = np.inf
RAD2DEG = 180.0 / math.pi
MARGIN = 1.0 - 1.0e-9  # relative safety margin of the no-arctangent threshold test
SLACK, TINY = 1.0 + 1.0e-9, 1.0e-9  # safety margin of the bounding-box threat test
BLOCK = 32  # rows decoded and priced together: the block's path and work arrays stay in cache


@njit(cache=True)
def _ground(H: np.ndarray, x: float, y: float) -> tuple[float, bool]:
    """H[round(y)-1, round(x)-1] with MATLAB rounding; (0, False) off the map or for NaN.
    H is one array of the DEM pair (``kernel_dem``)."""
    nrows, ncols = H.shape
    if not (x >= 0.5 and x < ncols + 0.5 and y >= 0.5 and y < nrows + 0.5):
        return 0.0, False
    col = int(x)  # x > 0: truncation is floor
    if x - col >= 0.5:
        col += 1
    row = int(y)
    if y - row >= 0.5:
        row += 1
    return H[row - 1, col - 1], True


@njit(cache=True)
def _distance(cx: float, cy: float, ax: float, ay: float, bx: float, by: float,
              d_ab: float) -> float:
    """xy distance from (cx, cy) to segment a-b (DistP2S.m's formula); d_ab = |a - b|."""
    if d_ab == 0.0:
        return math.sqrt((ax - cx) ** 2 + (ay - cy) ** 2)
    if ((ax - bx) * (cx - bx) + (ay - by) * (cy - by)) * \
            ((bx - ax) * (cx - ax) + (by - ay) * (cy - ay)) >= 0.0:
        return abs((bx - ax) * (cy - ay) - (by - ay) * (cx - ax)) / d_ab
    return min(math.sqrt((ax - cx) ** 2 + (ay - cy) ** 2),
               math.sqrt((bx - cx) ** 2 + (by - cy) ** 2))


@njit(cache=True)
def _clear(cx: float, cy: float, ax: float, ay: float, bx: float, by: float,
           reach: float) -> bool:
    """True if (cx, cy) is farther than ``reach`` from segment a-b along x or along y alone."""
    return (cx < min(ax, bx) - reach or cx > max(ax, bx) + reach
            or cy < min(ay, by) - reach or cy > max(ay, by) + reach)


@njit(cache=True)
def _tan_below(limit_deg: float) -> float:
    """tan(limit) less a margin, for the no-arctangent test; -1 (never) outside (0, 90)."""
    if 0.0 < limit_deg < 90.0:
        return math.tan(limit_deg / RAD2DEG) * MARGIN
    return -1.0


@njit(cache=True)
def _segments(x, y, z, H, first, work) -> None:
    """Fill the scratch arrays (``scratch``) of paths ``first``.. (the rows of x, y, z):
    ``work`` holds a row for each row of x (the callers price at most ``BLOCK`` rows).

    One call for all the rows a kernel prices: a helper called once per row, with the
    scratch arrays as arguments, would count references to each of them on every call
    (numba's atomic increments, about a sixth of a row's time). ``H`` is the DEM pair
    (``kernel_dem``): its float32 array where that one holds the map, else its float64."""
    a, dx, dy, da, nxy, k_in, k_out, on_map = work
    H32, H64 = H
    narrow = H32.shape[0] > 0
    n_pts = x.shape[1]
    n_seg = n_pts - 1
    for n in range(first, x.shape[0]):
        # absolute altitude a = z + ground(x, y) (docs/fidelity.md §P4)
        inside = True
        for p in range(n_pts):
            if narrow:
                g, ok = _ground(H32, x[n, p], y[n, p])
            else:
                g, ok = _ground(H64, x[n, p], y[n, p])
            inside = inside and ok
            a[n, p] = z[n, p] + g
        on_map[n] = inside
        # segment vectors, their xy norms, nearest non-zero projection before each (MyCost.m)
        last = 0
        for k in range(n_seg):
            dx[n, k] = x[n, k + 1] - x[n, k]
            dy[n, k] = y[n, k + 1] - y[n, k]
            da[n, k] = a[n, k + 1] - a[n, k]
            nxy[n, k] = math.sqrt(dx[n, k] * dx[n, k] + dy[n, k] * dy[n, k])
            if dx[n, k] != 0.0 or dy[n, k] != 0.0:
                last = k
            k_in[n, k] = last
        # ... and after each (the last segment if none)
        nxt = n_seg - 1
        for k in range(n_seg - 1, -1, -1):
            if dx[n, k] != 0.0 or dy[n, k] != 0.0:
                nxt = k
            k_out[n, k] = nxt


@njit(cache=True, inline="always")
def _length(dx, dy, da, n) -> float:
    """J1 = F_tr (eq. 25): the 3-D length of path n (its row of the scratch arrays)."""
    total = 0.0
    for k in range(dx.shape[1]):
        total += math.sqrt(dx[n, k] * dx[n, k] + dy[n, k] * dy[n, k] + da[n, k] * da[n, k])
    return total


@njit(cache=True)
def weighted_sum(w1: float, t1: float, w2: float, t2: float, w3: float, t3: float, w4: float,
                 t4: float) -> float:
    """w1 t1 + w2 t2 + w3 t3 + w4 t4, a zero weight dropping its term (so 0 x inf = 0)."""
    cost = 0.0
    if w1 != 0.0:
        cost += w1 * t1
    if w2 != 0.0:
        cost += w2 * t2
    if w3 != 0.0:
        cost += w3 * t3
    if w4 != 0.0:
        cost += w4 * t4
    return cost


@njit(cache=True)
def scratch(n_paths: int, n_pts: int) -> tuple:
    """The work arrays of the kernels for ``n_paths`` paths of K + 2 = ``n_pts`` points,
    one row a path (``_segments``): a block's (``BLOCK`` rows), allocated once per swarm
    or once per compiled optimizer loop, reused."""
    n_seg = n_pts - 1
    return (np.empty((n_paths, n_pts)), np.empty((n_paths, n_seg)), np.empty((n_paths, n_seg)),
            np.empty((n_paths, n_seg)), np.empty((n_paths, n_seg)),
            np.empty((n_paths, n_seg), np.int64), np.empty((n_paths, n_seg), np.int64),
            np.empty(n_paths, np.bool_))


@njit(cache=True)
def spso_kernel(x, y, z, H, threats, zmin, zmax, w_length, w_threat, w_altitude, w_smooth,
                drone_size, danger_dist, turning_max, climb_max, full, out):
    """The reference cost (MyCost.m) of N paths: out[n] = cost, J1, J2, J3, J4, in blocks
    of ``BLOCK`` paths with one set of work arrays (each path is priced alone)."""
    n = x.shape[0]
    work = scratch(BLOCK, x.shape[1])  # block_scratch's size: one compiled scratch
    tan_turn, tan_climb = _tan_below(turning_max), _tan_below(climb_max)
    for b in range(0, n, BLOCK):
        e = min(n, b + BLOCK)
        spso_rows(x[b:e], y[b:e], z[b:e], H, threats, zmin, zmax, w_length, w_threat,
                  w_altitude, w_smooth, drone_size, danger_dist, turning_max, climb_max,
                  tan_turn, tan_climb, full, out[b:e], work)


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def spso_rows(x, y, z, H, threats, zmin, zmax, w_length, w_threat, w_altitude, w_smooth,
              drone_size, danger_dist, turning_max, climb_max, tan_turn, tan_climb, full, out,
              work, first=0, stop_below=-INF):
    """``spso_kernel`` with the caller's work arrays (``scratch``) and no-arctangent
    thresholds (``_tan_below`` of the two limits): nothing is allocated. Rows ``first``..
    in order, up to the first that costs less than ``stop_below``: its index, else the
    number of rows (``price_until``)."""
    n_paths, n_pts = x.shape
    n_seg = n_pts - 1
    n_thr = threats.shape[0]
    mid = 0.5 * (zmin + zmax)
    stop_j2 = w_threat != 0.0 and not full  # an infinite J2 settles the cost
    _, dx, dy, da, nxy, k_in, k_out, on_map = work
    _segments(x, y, z, H, first, work)  # every row's segments first
    for n in range(first, n_paths):
        j1 = j2 = j3 = j4 = 0.0
        # J3, altitude over the waypoints: inf below ground (or off the map), else |z - mid|
        for p in range(1, n_pts - 1):
            if z[n, p] < 0.0:
                j3 = INF
            else:
                j3 += abs(z[n, p] - mid)
        if not on_map[n]:
            j3 = INF
        if j3 == INF and w_altitude != 0.0 and not full:
            out[n, 0] = INF
            continue
        # J2, threats: 0 beyond R + s + d, inf inside R + s, else (R + s + d) - D
        for t in range(n_thr):
            near = threats[t, 2] + drone_size
            far = near + danger_dist
            cx, cy, reach = threats[t, 0], threats[t, 1], far * SLACK + TINY
            for k in range(n_seg):
                if _clear(cx, cy, x[n, k], y[n, k], x[n, k + 1], y[n, k + 1], reach):
                    continue  # surely D > R + s + d: adds 0
                dist = _distance(cx, cy, x[n, k], y[n, k], x[n, k + 1], y[n, k + 1], nxy[n, k])
                if dist > far:
                    continue
                if dist < near:
                    j2 = INF
                    if stop_j2:
                        break
                else:
                    j2 += far - dist
            if j2 == INF and stop_j2:
                break
        if j2 == INF and stop_j2:
            out[n, 0] = INF
            continue
        # J1, length
        j1 = _length(dx, dy, da, n)
        # J4, smoothness in degrees at the interior points 1..K
        for i in range(1, n_pts - 1):
            ki, ko = k_in[n, i - 1], k_out[n, i]
            ux, uy, vx, vy = dx[n, ki], dy[n, ki], dx[n, ko], dy[n, ko]
            cross = abs(ux * vy - uy * vx)
            dot = ux * vx + uy * vy
            if not (dot > 0.0 and cross < dot * tan_turn):  # else surely below the threshold
                turning = math.atan2(cross, dot) * RAD2DEG
                if turning > turning_max:
                    j4 += turning
            nu, nv, a_in, a_out = nxy[n, ki], nxy[n, ko], da[n, i - 1], da[n, i]
            cross = abs(nu * a_out - a_in * nv)  # angle between (|u|, da_in) and (|v|, da_out)
            dot = nu * nv + a_in * a_out
            if not (dot > 0.0 and cross < dot * tan_climb):
                climb = abs(math.atan2(a_out, nv) * RAD2DEG - math.atan2(a_in, nu) * RAD2DEG)
                if climb > climb_max:
                    j4 += climb
        out[n, 1], out[n, 2], out[n, 3], out[n, 4] = j1, j2, j3, j4
        # cost = b1 J1 + b2 J2 + b3 J3 + b4 J4 (a zero weight drops its term)
        out[n, 0] = weighted_sum(w_length, j1, w_threat, j2, w_altitude, j3, w_smooth, j4)
        if out[n, 0] < stop_below:  # (an infeasible row, +inf, never stops the loop)
            return n
    return n_paths


@njit(cache=True)
def paper_kernel(x, y, z, H, threats, zmin, zmax, w_safety, w_travel, w_altitude, w_smooth,
                 drone_radius, beta_turn, beta_climb, full, out):
    """Eqs. (22)-(28) for N paths: out[n] = J_s, F_sa, F_tr, F_ac, F_sm, in blocks of
    ``BLOCK`` paths with one set of work arrays (each path is priced alone)."""
    n = x.shape[0]
    work = scratch(BLOCK, x.shape[1])  # block_scratch's size: one compiled scratch
    for b in range(0, n, BLOCK):
        e = min(n, b + BLOCK)
        paper_rows(x[b:e], y[b:e], z[b:e], H, threats, zmin, zmax, w_safety, w_travel,
                   w_altitude, w_smooth, drone_radius, beta_turn, beta_climb, full, out[b:e],
                   work)


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def paper_rows(x, y, z, H, threats, zmin, zmax, w_safety, w_travel, w_altitude, w_smooth,
               drone_radius, beta_turn, beta_climb, full, out, work, first=0, stop_below=-INF):
    """``paper_kernel`` with the caller's work arrays (``scratch``): nothing is allocated.
    Rows ``first``.. in order, up to the first that costs less than ``stop_below``: its
    index, else the number of rows (``price_until``)."""
    n_paths, n_pts = x.shape
    n_seg = n_pts - 1
    n_thr = threats.shape[0]
    mid = 0.5 * (zmin + zmax)
    _, dx, dy, da, nxy, k_in, k_out, on_map = work
    _segments(x, y, z, H, first, work)  # every row's segments first
    for n in range(first, n_paths):
        f_sa = f_tr = f_ac = f_sm = 0.0
        # F_ac, eqs. (26)-(27): |h - h_bar| in [h_min, h_max], else inf
        for p in range(1, n_pts - 1):
            h = z[n, p]
            if h >= zmin and h <= zmax:
                f_ac += abs(h - mid)
            else:
                f_ac = INF
        if not on_map[n]:
            f_ac = INF
        if f_ac == INF and w_altitude != 0.0 and not full:
            out[n, 0] = INF
            continue
        # F_sa, eqs. (23)-(24): inf if a segment comes within r_u + r_tau of a threat axis
        for t in range(n_thr):
            cx, cy, reach = threats[t, 0], threats[t, 1], threats[t, 2] + drone_radius
            for k in range(n_seg):
                if _clear(cx, cy, x[n, k], y[n, k], x[n, k + 1], y[n, k + 1],
                          reach * SLACK + TINY):
                    continue  # surely D > r_u + r_tau
                d = _distance(cx, cy, x[n, k], y[n, k], x[n, k + 1], y[n, k + 1], nxy[n, k])
                if d <= reach:
                    f_sa = INF
                    break
            if f_sa == INF:
                break
        if f_sa == INF and w_safety != 0.0 and not full:
            out[n, 0] = INF
            continue
        # F_tr, eq. (25)
        f_tr = _length(dx, dy, da, n)
        # F_sm, eq. (28): beta1 sum turning + beta2 sum |climb change|, in radians
        turn_sum = climb_sum = 0.0
        for i in range(1, n_pts - 1):
            ki, ko = k_in[n, i - 1], k_out[n, i]
            ux, uy, vx, vy = dx[n, ki], dy[n, ki], dx[n, ko], dy[n, ko]
            turn_sum += math.atan2(abs(ux * vy - uy * vx), ux * vx + uy * vy)
            climb_sum += abs(math.atan2(da[n, i], nxy[n, ko])
                             - math.atan2(da[n, i - 1], nxy[n, ki]))
        f_sm = beta_turn * turn_sum + beta_climb * climb_sum
        out[n, 1], out[n, 2], out[n, 3], out[n, 4] = f_sa, f_tr, f_ac, f_sm
        # J_s = w1 F_sa + w2 F_tr + w3 F_ac + w4 F_sm, eq. (22)
        out[n, 0] = weighted_sum(w_safety, f_sa, w_travel, f_tr, w_altitude, f_ac, w_smooth, f_sm)
        if out[n, 0] < stop_below:  # (an infeasible row, +inf, never stops the loop)
            return n
    return n_paths


def fused_terms(variant: str, x: np.ndarray, y: np.ndarray, z: np.ndarray, H: np.ndarray,
                threats: np.ndarray, z_bounds: tuple[float, float],
                params: SpsoCostParams | PaperCostParams, full: bool = True) -> np.ndarray:
    """(N, 5) cost and terms of N paths (x, y, z: (N, K+2); z above ground) in one pass.

    With ``full=False`` only column 0 is meaningful for infeasible rows (their cost is +inf).
    """
    x, y, z = (np.ascontiguousarray(v, dtype=np.float64) for v in (x, y, z))
    H = dem_pair(np.ascontiguousarray(H, dtype=np.float64))  # the kernels' one DEM type
    threats = np.ascontiguousarray(threats, dtype=np.float64).reshape(-1, 3)
    out = np.zeros((x.shape[0], 5))
    zmin, zmax = float(z_bounds[0]), float(z_bounds[1])
    if variant == "spso":
        p = params
        spso_kernel(x, y, z, H, threats, zmin, zmax, p.w_length, p.w_threat, p.w_altitude,
                    p.w_smooth, p.drone_size, p.danger_factor * p.drone_size, p.turning_max,
                    p.climb_max, full, out)
    elif variant == "paper":
        p = params
        paper_kernel(x, y, z, H, threats, zmin, zmax, p.w_safety, p.w_travel, p.w_altitude,
                     p.w_smooth, p.drone_radius, p.beta_turn, p.beta_climb, full, out)
    else:
        raise ValueError(f"cost: unknown variant {variant!r}; expected 'spso' or 'paper'")
    return out


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def spherical_paths_kernel(X: np.ndarray, start: np.ndarray, end: np.ndarray, ncols: float,
                           nrows: float, zlo: float, zhi: float, azimuth_from_y: bool,
                           x: np.ndarray, y: np.ndarray, z: np.ndarray) -> None:
    """SPSO's decoding (docs/fidelity.md §P7) fused with the path arrays.

    The same steps, in the same order, as ``encoding.Spherical.decode_swarm``: each
    coordinate is clipped to its box as soon as it is computed and is the next one's base.
    """
    n_paths, dim = X.shape
    k = dim // 3
    for n in range(n_paths):
        px, py, pz = start[0], start[1], start[2]
        x[n, 0], y[n, 0], z[n, 0] = px, py, pz
        for j in range(k):
            r, psi, phi = X[n, 3 * j], X[n, 3 * j + 1], X[n, 3 * j + 2]
            horizontal = r * math.cos(psi)
            if azimuth_from_y:
                dx, dy = horizontal * math.sin(phi), horizontal * math.cos(phi)
            else:
                dx, dy = horizontal * math.cos(phi), horizontal * math.sin(phi)
            px = min(max(px + dx, 1.0), ncols)
            py = min(max(py + dy, 1.0), nrows)
            pz = min(max(pz + r * math.sin(psi), zlo), zhi)
            x[n, j + 1], y[n, j + 1], z[n, j + 1] = px, py, pz
        x[n, k + 1], y[n, k + 1], z[n, k + 1] = end[0], end[1], end[2]


def spherical_paths(encoding, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """x, y, z (N, K+2) of whole paths from spherical search vectors (``encoding.Spherical``)."""
    X = np.ascontiguousarray(X, dtype=np.float64)
    n, k = X.shape[0], encoding.waypoints
    x, y, z = np.empty((n, k + 2)), np.empty((n, k + 2)), np.empty((n, k + 2))
    zlo, zhi = encoding.z_bounds
    spherical_paths_kernel(X, np.asarray(encoding.start, dtype=np.float64),
                           np.asarray(encoding.end, dtype=np.float64), float(encoding.ncols),
                           float(encoding.nrows), float(zlo), float(zhi),
                           bool(encoding.azimuth_from_y), x, y, z)
    return x, y, z


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def cartesian_paths(X: np.ndarray, start: np.ndarray, end: np.ndarray, x: np.ndarray,
                    y: np.ndarray, z: np.ndarray) -> None:
    """The Cartesian decoding of the rows of X into x, y, z (N, K+2): start, the K waypoints
    (x, y, z interleaved in X), end."""
    k = X.shape[1] // 3
    for i in range(X.shape[0]):
        x[i, 0], y[i, 0], z[i, 0] = start[0], start[1], start[2]
        for j in range(k):
            x[i, j + 1], y[i, j + 1], z[i, j + 1] = X[i, 3 * j], X[i, 3 * j + 1], X[i, 3 * j + 2]
        x[i, k + 1], y[i, k + 1], z[i, k + 1] = end[0], end[1], end[2]


# ---- rows priced inside compiled loops: what an optimizer's sweep calls (``row_kernel``) ----


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def decode_and_price(X: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray,
                     out: np.ndarray, work: tuple, spherical: bool, start: np.ndarray,
                     end: np.ndarray, ncols: float, nrows: float, zlo: float, zhi: float,
                     azimuth_from_y: bool, variant: int, H: np.ndarray, threats: np.ndarray,
                     zmin: float, zmax: float, cp: np.ndarray) -> None:
    """The rows X (m, D) decoded into x, y, z (m, K+2), and their cost and terms in out
    (m, 5) by the variant's kernel (``full=False``), with ``work`` (``scratch(BLOCK, K + 2)``):
    nothing is allocated. The same steps as ``TerrainProblem.evaluate`` (each row priced
    alone); ``cp`` holds the variant's four weights and then its other parameters, in the
    kernels' argument order (spso: then the two no-arctangent thresholds, computed once by
    ``row_kernel``).

    It and the row functions it calls are inlined (``inline="always"``) into the compiled
    loops that call them (``price_rows``, the optimizers' sweeps): a call per row with some
    twenty arguments cost as much as a third of the row (SPSO's loop on s1: 142 -> 99 ms a
    run, same numbers); inlining changes no float operation. A caller passes the arguments
    by name (an inlined function takes no ``*args``)."""
    decode_rows(X, x, y, z, spherical, start, end, ncols, nrows, zlo, zhi, azimuth_from_y)
    price_until(x, y, z, out, work, 0, -INF, variant, H, threats, zmin, zmax, cp)


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def decode_rows(X: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray, spherical: bool,
                start: np.ndarray, end: np.ndarray, ncols: float, nrows: float, zlo: float,
                zhi: float, azimuth_from_y: bool) -> None:
    """The rows X (m, D) decoded into the whole paths x, y, z (m, K+2)."""
    if spherical:
        spherical_paths_kernel(X, start, end, ncols, nrows, zlo, zhi, azimuth_from_y, x, y, z)
    else:
        cartesian_paths(X, start, end, x, y, z)


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def price_until(x: np.ndarray, y: np.ndarray, z: np.ndarray, out: np.ndarray, work: tuple,
                first: int, stop_below: float, variant: int, H: np.ndarray,
                threats: np.ndarray, zmin: float, zmax: float, cp: np.ndarray) -> int:
    """The decoded paths ``first``.. priced in order into out (m, 5) by the variant's kernel
    (``full=False``), up to the first that costs less than ``stop_below``: its index, else
    m. An exact asynchronous loop prices a block of rows in one pass with it and stops where
    the global best changes (``pso_kernel.async_terrain_sweep``): the rows' loop in one
    piece is a fifth faster a row than priced one at a time (SPSO's spherical swarms on s1:
    460 against 585 ns)."""
    if variant == 0:
        return spso_rows(x, y, z, H, threats, zmin, zmax, cp[0], cp[1], cp[2], cp[3], cp[4],
                         cp[5], cp[6], cp[7], cp[8], cp[9], False, out, work, first, stop_below)
    return paper_rows(x, y, z, H, threats, zmin, zmax, cp[0], cp[1], cp[2], cp[3], cp[4],
                      cp[5], cp[6], False, out, work, first, stop_below)


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def price_rows(X: np.ndarray, costs: np.ndarray, x: np.ndarray, y: np.ndarray, z: np.ndarray,
               out: np.ndarray, work: tuple, spherical: bool, start: np.ndarray,
               end: np.ndarray, ncols: float, nrows: float, zlo: float, zhi: float,
               azimuth_from_y: bool, variant: int, H: np.ndarray, threats: np.ndarray,
               zmin: float, zmax: float, cp: np.ndarray) -> None:
    """costs[i] = the cost of row X[i] for a block of m <= BLOCK rows, with x, y, z (m, K+2)
    and out (m, 5) as scratch: ``decode_and_price``, then the costs (each row is priced
    alone, so a row's cost does not depend on the block it is in)."""
    decode_and_price(X, x, y, z, out, work, spherical, start, end, ncols, nrows, zlo, zhi,
                     azimuth_from_y, variant, H, threats, zmin, zmax, cp)
    for i in range(X.shape[0]):
        costs[i] = out[i, 0]


@njit(cache=True, inline="always")  # inlined into compiled callers: see decode_and_price
def block_scratch(dim: int) -> tuple:
    """The path arrays x, y, z (BLOCK, K+2), out (BLOCK, 5) and ``scratch(BLOCK, K + 2)`` of
    ``price_rows`` for candidates of ``dim`` = 3K coordinates."""
    k2 = dim // 3 + 2
    return (np.empty((BLOCK, k2)), np.empty((BLOCK, k2)), np.empty((BLOCK, k2)),
            np.zeros((BLOCK, 5)), scratch(BLOCK, k2))


@njit(cache=True, inline="always")
def rows_finite(X: np.ndarray, start: int, stop: int) -> bool:
    """Whether rows start..stop-1 of X hold only finite numbers (``np.isfinite(X).all()``):
    each row's test accumulated without a branch, so it vectorises (500 x 30: 3.1 against
    11.8 us for a test that leaves at the first non-finite number, on the 2-core VM)."""
    for i in range(start, stop):
        finite = True
        for d in range(X.shape[1]):
            finite &= math.isfinite(X[i, d])
        if not finite:
            return False
    return True


@njit(cache=True)
def cost_swarm(X: np.ndarray, costs: np.ndarray, spherical: bool, start: np.ndarray,
               end: np.ndarray, ncols: float, nrows: float, zlo: float, zhi: float,
               azimuth_from_y: bool, variant: int, H: np.ndarray, threats: np.ndarray,
               zmin: float, zmax: float, cp: np.ndarray) -> bool:
    """``TerrainProblem.evaluate`` of the swarm X (N, D) in one call: costs[n] for every row.

    The decoding and the variant's kernel (``full=False``) as ``fused_terms`` runs them, with
    ``price_rows``' arguments after its scratch arrays; False (nothing priced) if X holds
    NaN or inf. Rows go through in blocks of ``BLOCK`` with one set of path arrays
    (``price_rows``): every row is priced alone, so the numbers do not depend on the block,
    and the work arrays stay the same small size whatever N is (a swarm of 5,000 is priced
    as fast per path as one of 500).
    """
    n, dim = X.shape
    if not rows_finite(X, 0, n):  # the problem refuses non-finite candidates
        return False
    x, y, z, out, work = block_scratch(dim)
    price_blocks(X, costs, x, y, z, out, work, spherical, start, end, ncols, nrows, zlo, zhi,
                 azimuth_from_y, variant, H, threats, zmin, zmax, cp)
    return True


@njit(cache=True)
def price_blocks(X: np.ndarray, costs: np.ndarray, x: np.ndarray, y: np.ndarray,
                 z: np.ndarray, out: np.ndarray, work: tuple, spherical: bool,
                 start: np.ndarray, end: np.ndarray, ncols: float, nrows: float, zlo: float,
                 zhi: float, azimuth_from_y: bool, variant: int, H: tuple,
                 threats: np.ndarray, zmin: float, zmax: float, cp: np.ndarray) -> None:
    """``cost_swarm``'s blocks, ``price_rows`` on each block of rows: costs[n] for every row
    of X, with the scratch x, y, z, out, work of ``block_scratch``.

    ``price_rows``' steps written out here, one level of inlining deep: the decoding
    (``decode_rows``), the variant's rows (``price_until``'s call, ``full=False``, from the
    first row, no stop), then the costs. The same calls in the same order, so the same
    numbers; numba copies an inlined function's whole body, with every function already
    inlined into it, once per level (``inline="always"``), so the four nested levels of
    ``price_rows`` cost several times the compile of this one."""
    for b in range(0, X.shape[0], BLOCK):
        m = min(BLOCK, X.shape[0] - b)
        Xb, xb, yb, zb, ob = X[b:b + m], x[:m], y[:m], z[:m], out[:m]
        # the rows decoded into whole paths (decode_rows)
        if spherical:
            spherical_paths_kernel(Xb, start, end, ncols, nrows, zlo, zhi, azimuth_from_y,
                                   xb, yb, zb)
        else:
            cartesian_paths(Xb, start, end, xb, yb, zb)
        # priced by the variant's kernel (price_until from row 0, no stop)
        if variant == 0:
            spso_rows(xb, yb, zb, H, threats, zmin, zmax, cp[0], cp[1], cp[2], cp[3], cp[4],
                      cp[5], cp[6], cp[7], cp[8], cp[9], False, ob, work, 0, -INF)
        else:
            paper_rows(xb, yb, zb, H, threats, zmin, zmax, cp[0], cp[1], cp[2], cp[3], cp[4],
                       cp[5], cp[6], False, ob, work, 0, -INF)
        for i in range(m):
            costs[b + i] = ob[i, 0]


def compact_dem(H: np.ndarray) -> np.ndarray:
    """The DEM as the kernels read it: float32 where every height is a float32 exactly (then
    every lookup returns the same float64 value), else float64. Half the bytes keep more of
    the map in cache during a swarm's lookups (s1: the optimizers' runs priced 7-9 % faster,
    the same numbers).

    A read-only array that owns its data (the loader's shared DEMs, which nobody may modify:
    ``dem._cached_load``) is converted once while it lives, not once per problem (1.6 ms a
    run on s1, 2-3 % of it); any other array each time."""
    return _compact_and_pair(H)[0]


def kernel_dem(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``dem_pair(compact_dem(H))``, the DEM of ``row_kernel``: a shared DEM's (see
    ``compact_dem``) is built once while it lives, so the problems on it share one."""
    return _compact_and_pair(H)[1]


def dem_pair(H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The DEM as every compiled function takes it: (float32, float64), H (float32 or
    float64, C-contiguous) in its own slot and an empty (0, 0) array in the other, both
    read-only (H's through a view: the caller's array keeps its flags).

    One numba type whatever the DEM's dtype: a float32 array and a float64 one are two
    types, and every compiled function they reach (the cost, each fused loop) would be
    compiled once for each. The lookups read the slot that holds the map (``_segments``)
    and return the same float64 values."""
    view = H.view()
    view.setflags(write=False)
    if H.dtype == np.float32:
        return view, _NO_F64
    if H.dtype == np.float64:
        return _NO_F32, view
    raise ValueError(f"DEM: dtype must be float32 or float64, got {H.dtype}")


_NO_F32, _NO_F64 = np.empty((0, 0), np.float32), np.empty((0, 0), np.float64)
_NO_F32.setflags(write=False)
_NO_F64.setflags(write=False)


def _compact_and_pair(H: np.ndarray) -> tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]:
    """``compact_dem(H)`` and its ``dem_pair``, kept while a shared DEM lives."""
    shared = not H.flags.writeable and H.base is None if isinstance(H, np.ndarray) else False
    if shared:
        known = _COMPACT.get(id(H))
        if known is not None and known[0]() is H:
            return known[1]
    compact = _compact(H)
    if not shared:
        return compact, dem_pair(compact)
    for key in [k for k, (ref, _) in _COMPACT.items() if ref() is None]:
        del _COMPACT[key]  # arrays that died
    compact.setflags(write=False)  # shared by every problem on this DEM
    _COMPACT[id(H)] = (weakref.ref(H), (compact, dem_pair(compact)))
    return _COMPACT[id(H)][1]


_COMPACT: dict[int, tuple[weakref.ref, tuple[np.ndarray, tuple[np.ndarray, np.ndarray]]]] = {}


def _compact(H: np.ndarray) -> np.ndarray:
    H = np.asarray(H)
    compact = H.astype(np.float32)
    if np.array_equal(compact, H):
        return np.ascontiguousarray(compact)
    return np.ascontiguousarray(H, dtype=np.float64)


def row_kernel(problem) -> tuple:
    """The arguments of ``price_rows`` after its scratch arrays, for a ``TerrainProblem``;
    its DEM as the pair of ``kernel_dem`` (one compiled type for float32 and float64 maps)."""
    encoding, p = problem.encoding, problem.cost_params
    if problem.cost == "spso":
        cp = [p.w_length, p.w_threat, p.w_altitude, p.w_smooth, p.drone_size,
              p.danger_factor * p.drone_size, p.turning_max, p.climb_max,
              _tan_below(float(p.turning_max)), _tan_below(float(p.climb_max))]
    else:
        cp = [p.w_safety, p.w_travel, p.w_altitude, p.w_smooth, p.drone_radius, p.beta_turn,
              p.beta_climb, 0.0, 0.0, 0.0]
    spherical = encoding.name == "spherical"
    zlo, zhi = encoding.z_bounds
    zmin, zmax = problem.scenario.z_bounds
    return (spherical, np.asarray(problem.scenario.start, dtype=np.float64),
            np.asarray(problem.scenario.end, dtype=np.float64), float(problem.dem.shape[1]),
            float(problem.dem.shape[0]), float(zlo), float(zhi),
            bool(getattr(encoding, "azimuth_from_y", False)), 0 if problem.cost == "spso" else 1,
            kernel_dem(problem.dem),
            np.ascontiguousarray(problem.scenario.threats, dtype=np.float64).reshape(-1, 3),
            float(zmin), float(zmax), np.asarray(cp, dtype=np.float64))
