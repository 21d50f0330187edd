"""The single-UAV cost: hand-computed terms, numba kernel == numpy reference, golden values."""

from __future__ import annotations

import math
import pickle

import numpy as np
import pytest

from uavbench.problems.base import Problem
from uavbench.problems.terrain.cost import (
    PaperCostParams,
    SpsoCostParams,
    paper_terms,
    segment_distances,
    spso_terms,
)
from uavbench.problems.terrain.dem import load_dem
from uavbench.problems.terrain.kernel import fused_terms
from uavbench.problems.terrain.problem import TerrainProblem, make_problem
from uavbench.problems.terrain.scenario import load_scenario, read_config

Z = (100.0, 200.0)
FLAT = np.full((60, 60), 10.0)
ONE_THREAT = np.array([[30.0, 30.0, 5.0]])  # R + s = 6, R + s + d = 16
NAMES = {"spso": ("J1", "J2", "J3", "J4"), "paper": ("F_sa", "F_tr", "F_ac", "F_sm")}


def both(variant, points, H=FLAT, threats=ONE_THREAT, params=None):
    """The terms of one path from the numpy reference and from the kernel (must agree)."""
    P = np.asarray(points, dtype=np.float64)[None]
    x, y, z = P[..., 0], P[..., 1], P[..., 2]
    reference = spso_terms if variant == "spso" else paper_terms
    params = params or (SpsoCostParams() if variant == "spso" else PaperCostParams())
    ref = {k: float(v[0]) for k, v in reference(x, y, z, H, threats, Z, params).items()}
    out = fused_terms(variant, x, y, z, H, threats, Z, params, full=True)[0]
    fast = dict(zip(("cost", *NAMES[variant]), out.tolist(), strict=True))
    for key, value in ref.items():
        assert fast[key] == pytest.approx(value, rel=1e-12, abs=1e-12), key
    assert fused_terms(variant, x, y, z, H, threats, Z, params, full=False)[0, 0] == \
        pytest.approx(ref["cost"], rel=1e-12)
    return ref


def vertical(xc):
    """A path along x = xc from y = 10 to y = 50, then a harmless step to y = 55."""
    return [(xc, 10, 150), (xc, 50, 150), (xc, 55, 150)]


# ---- J2 / F_sa: the danger zone --------------------------------------------------------------


@pytest.mark.parametrize("xc, j2, f_sa", [
    (46.0, 0.0, 0.0),        # D = R+s+d exactly: (R+s+d) - D = 0
    (40.0, 6.0, 0.0),        # D = 10: 16 - 10
    (36.5, 9.5, 0.0),        # D = 6.5
    (36.0, 10.0, math.inf),  # D = R+s exactly: not < R+s, so finite (= d); paper: D <= r_u + R
    (35.5, math.inf, math.inf),  # inside R + s
])
def test_threat_term_at_and_around_the_boundaries(xc, j2, f_sa):
    assert both("spso", vertical(xc))["J2"] == j2
    assert both("paper", vertical(xc))["F_sa"] == f_sa


def test_threat_distance_is_to_the_segment_not_the_line():
    # the segment (30,38)-(30,60) points at the centre (30,30): nearest end at distance 8
    assert both("spso", [(30, 38, 150), (30, 60, 150), (35, 60, 150)])["J2"] == 8.0


def test_zero_length_segment_uses_the_distance_to_its_point():
    # segment 0 is the point (38,30): D = 8; segment 1 (38,30)-(38,60): D = 8 too
    assert both("spso", [(38, 30, 150), (38, 30, 150), (38, 60, 150)])["J2"] == 16.0
    d = segment_distances(np.array([[38.0, 38.0]]), np.array([[30.0, 30.0]]), ONE_THREAT)
    assert d.shape == (1, 1, 1) and d[0, 0, 0] == 8.0


# ---- J3 / F_ac: altitude -----------------------------------------------------------------------


def test_altitude_terms_over_waypoints_only():
    pts = [(10, 10, 0), (12, 10, 150), (14, 10, 130), (16, 10, 175), (18, 10, 500)]
    assert both("spso", pts)["J3"] == 45.0
    assert both("paper", pts)["F_ac"] == 45.0
    assert both("paper", [(10, 10, 0), (12, 10, 100), (14, 10, 200), (16, 10, 9)])["F_ac"] == 100
    assert both("spso", [(10, 10, 150), (12, 10, 0.0), (14, 10, 150)])["J3"] == 150.0


def test_waypoint_below_ground_is_infeasible():
    pts = [(10, 10, 150), (12, 10, -0.5), (14, 10, 150)]
    assert both("spso", pts)["J3"] == math.inf and both("spso", pts)["cost"] == math.inf
    assert both("paper", [(10, 10, 150), (12, 10, 99.9), (14, 10, 150)])["F_ac"] == math.inf
    assert both("paper", [(10, 10, 150), (12, 10, 200.1), (14, 10, 150)])["F_ac"] == math.inf


def test_waypoint_off_the_map_is_infeasible():
    pts = [(10, 10, 150), (60.6, 10, 150), (14, 10, 150)]  # x rounds to column 61 of 60
    assert both("spso", pts)["J3"] == math.inf and both("paper", pts)["F_ac"] == math.inf
    assert both("spso", [(10, 10, 150), (60.4, 10, 150), (14, 10, 150)])["J3"] == 0.0


# ---- J1: length with absolute altitudes -----------------------------------------------------


def test_length_uses_absolute_altitude_and_the_ground_convention():
    H = np.zeros((60, 60))
    H[:, 20:] = 50.0  # columns 21.. (x >= 20.5)
    t = both("spso", [(10, 10, 150), (30, 10, 150), (30, 20, 150)], H=H)
    assert t["J1"] == pytest.approx(math.hypot(20, 50) + 10, rel=1e-15)
    t = both("spso", [(10, 10, 150), (20.49, 10, 150), (20.49, 20, 150)], H=H)
    assert t["J1"] == pytest.approx(10.49 + 10, rel=1e-15)  # x 20.49 -> column 20: ground 0
    t = both("spso", [(10, 10, 150), (20.5, 10, 150), (20.5, 20, 150)], H=H)
    assert t["J1"] == pytest.approx(math.hypot(10.5, 50) + 10, rel=1e-15)  # 20.5 -> column 21


# ---- J4 / F_sm: smoothness -------------------------------------------------------------------


def turn(theta_deg):
    t = math.radians(theta_deg)
    return [(10, 10, 150), (20, 10, 150), (20 + 10 * math.cos(t), 10 + 10 * math.sin(t), 150)]


def climb(theta_deg):
    return [(10, 10, 150), (20, 10, 150), (30, 10, 150 + 10 * math.tan(math.radians(theta_deg)))]


def test_turning_just_under_and_over_45_degrees():
    assert both("spso", turn(44.9))["J4"] == 0.0
    assert both("spso", turn(45.1))["J4"] == pytest.approx(45.1, rel=1e-12)
    assert both("spso", turn(170.0))["J4"] == pytest.approx(170.0, rel=1e-12)
    assert both("paper", turn(44.9))["F_sm"] == pytest.approx(math.radians(44.9), rel=1e-12)


def test_thresholds_are_parameters():
    wide = SpsoCostParams(turning_max=100.0, climb_max=10.0)
    assert both("spso", turn(95.0), params=wide)["J4"] == 0.0
    assert both("spso", turn(120.0), params=wide)["J4"] == pytest.approx(120.0, rel=1e-12)
    assert both("spso", climb(10.5), params=wide)["J4"] == pytest.approx(10.5, rel=1e-12)
    assert both("spso", climb(9.5), params=wide)["J4"] == 0.0


def test_climb_change_just_under_and_over_45_degrees():
    assert both("spso", climb(44.9))["J4"] == 0.0
    assert both("spso", climb(45.1))["J4"] == pytest.approx(45.1, rel=1e-12)
    assert both("spso", climb(-60.0))["J4"] == pytest.approx(60.0, rel=1e-12)
    assert both("paper", climb(30.0))["F_sm"] == pytest.approx(math.radians(30.0), rel=1e-12)


A = math.degrees(math.atan2(20, 10))  # the climb angle of a 20 m rise over 10 cells


@pytest.mark.parametrize("points, j4", [
    # vertical segment inside: P1 looks ahead to segment 2, P2 back to segment 0
    ([(10, 10, 150), (20, 10, 150), (20, 10, 170), (30, 10, 150)], A + (A + A)),
    # no earlier non-zero projection: the first segment's zero vector (climb_in = 90)
    ([(10, 10, 150), (10, 10, 170), (20, 10, 150)], 90.0 + A),
    # no later non-zero projection: the last (zero) one (climb_out = 90)
    ([(10, 10, 150), (20, 10, 150), (20, 10, 170)], 90.0),
    # a repeated first point: climb_in = atan2(0, 0) = 0, a 26.6-degree change: below 45
    ([(10, 10, 150), (10, 10, 150), (20, 10, 155)], 0.0),
    # a right-angle turn across a repeated point counts at both interior points
    ([(10, 10, 150), (20, 10, 150), (20, 10, 150), (20, 20, 150)], 180.0),
])
def test_zero_projection_substitution_rule(points, j4):
    assert both("spso", points)["J4"] == pytest.approx(j4, rel=1e-12)


def test_paper_smoothness_in_radians_with_substitution():
    pts = [(10, 10, 150), (20, 10, 150), (20, 10, 170), (30, 10, 150)]
    assert both("paper", pts)["F_sm"] == pytest.approx(3 * math.atan2(20, 10), rel=1e-12)


# ---- weights and parameters -------------------------------------------------------------------


def test_weighted_totals():
    pts = [(30, 10, 150), (40, 30, 130), (45, 50, 175), (40, 55, 150)]
    t = both("spso", pts)
    assert t["cost"] == pytest.approx(5 * t["J1"] + t["J2"] + 10 * t["J3"] + t["J4"], rel=1e-15)
    p = both("paper", pts)
    assert p["cost"] == pytest.approx(p["F_tr"] + p["F_ac"] + p["F_sm"], rel=1e-15)
    assert p["F_tr"] == t["J1"] and p["F_ac"] == t["J3"]
    # a zero weight drops its term, even an infinite one
    dropped = both("spso", vertical(35.5), params=SpsoCostParams(w_threat=0.0))
    assert dropped["J2"] == math.inf and math.isfinite(dropped["cost"])
    # a bigger danger distance reaches farther
    assert both("spso", vertical(46.0), params=SpsoCostParams(danger_factor=11.0))["J2"] == 1.0


@pytest.mark.parametrize("make, field", [
    (lambda: SpsoCostParams(w_length=-1.0), "SpsoCostParams.w_length"),
    (lambda: SpsoCostParams(turning_max=math.nan), "SpsoCostParams.turning_max"),
    (lambda: PaperCostParams(drone_radius="1"), "PaperCostParams.drone_radius"),
])
def test_bad_cost_parameters_name_the_field(make, field):
    with pytest.raises(ValueError, match=field):
        make()


# ---- kernel == numpy reference on random swarms ------------------------------------------------


@pytest.mark.parametrize("variant", ["spso", "paper"])
@pytest.mark.parametrize("seed, k", [(0, 10), (1, 10), (2, 3)])
def test_kernel_matches_reference_on_random_swarms(variant, seed, k):
    rng = np.random.default_rng(seed)
    H = rng.random((80, 100)) * 300 - 20  # some ground below sea level
    H[H < 0] = 0
    threats = np.column_stack([rng.uniform(1, 100, 5), rng.uniform(1, 80, 5),
                               rng.uniform(2, 12, 5)])
    n = 600
    x = rng.uniform(0.0, 101.0, (n, k + 2))    # a few points off the map
    y = rng.uniform(1.0, 80.0, (n, k + 2))
    z = rng.uniform(-5.0, 210.0, (n, k + 2))   # some below ground or outside [100, 200]
    local = rng.random((n, 1)) < 0.5           # half the paths: short hops, mostly feasible
    x = np.where(local, 50 + np.cumsum(rng.normal(0, 2, (n, k + 2)), 1).clip(-45, 45), x)
    y = np.where(local, 40 + np.cumsum(rng.normal(0, 2, (n, k + 2)), 1).clip(-35, 35), y)
    z = np.where(local, rng.uniform(100, 200, (n, k + 2)), z)
    repeat = rng.random((n, k + 2)) < 0.15     # repeated points: zero-length segments
    repeat[:, 0] = False
    for arr in (x, y):
        arr[repeat] = np.roll(arr, 1, axis=1)[repeat]
    far = rng.random(n) < 0.3                  # some paths with no threat nearby at all
    x[far], y[far] = 95.0 + 0.1 * rng.random((far.sum(), k + 2)), 75.0
    reference = spso_terms if variant == "spso" else paper_terms
    params = SpsoCostParams() if variant == "spso" else PaperCostParams()
    ref = reference(x, y, z, H, threats, Z, params)
    out = fused_terms(variant, x, y, z, H, threats, Z, params, full=True)
    assert np.isfinite(ref["cost"]).sum() > 50 and np.isinf(ref["cost"]).sum() > 50
    for col, name in enumerate(("cost", *NAMES[variant])):
        expected, got = ref[name], out[:, col]
        assert np.array_equal(np.isinf(expected), np.isinf(got)), name
        finite = np.isfinite(expected)
        np.testing.assert_allclose(got[finite], expected[finite], rtol=1e-9, atol=0, err_msg=name)
    fast = fused_terms(variant, x, y, z, H, threats, Z, params, full=False)[:, 0]
    assert np.array_equal(np.isinf(fast), np.isinf(ref["cost"]))
    np.testing.assert_allclose(fast[np.isfinite(fast)], ref["cost"][np.isfinite(fast)], rtol=1e-9)


# ---- the problem: batching, decoding, configs ----------------------------------------------


def e1(**overrides) -> TerrainProblem:
    fields = read_config("e1")
    fields.pop("kind")
    return make_problem(**{**fields, **overrides})


@pytest.mark.parametrize("backend", ["numba", "numpy"])
@pytest.mark.parametrize("encoding", ["cartesian", "spherical"])
@pytest.mark.parametrize("cost", ["spso", "paper"])
def test_swarm_evaluation_equals_rows_one_at_a_time(backend, encoding, cost):
    problem = e1(backend=backend, encoding=encoding, cost=cost)
    lower, upper = problem.bounds
    rng = np.random.default_rng(5)
    X = lower + (upper - lower) * rng.random((40, problem.dim)) * 0.2  # near the start: some finite
    f = problem.evaluate(X)
    assert f.shape == (40,) and f.dtype == np.float64
    assert np.array_equal(f, np.concatenate([problem.evaluate(X[i:i + 1]) for i in range(40)]))
    terms = problem.terms(X)
    assert set(terms) == {"cost", *NAMES[cost]}
    assert np.array_equal(np.isinf(terms["cost"]), np.isinf(f))
    np.testing.assert_allclose(terms["cost"][np.isfinite(f)], f[np.isfinite(f)], rtol=1e-12)


def test_backends_agree_on_the_problem():
    rng = np.random.default_rng(9)
    fast, slow = e1(encoding="spherical"), e1(encoding="spherical", backend="numpy")
    lower, upper = fast.bounds
    X = lower + (upper - lower) * rng.random((300, 30))
    a, b = fast.evaluate(X), slow.evaluate(X)
    assert np.array_equal(np.isinf(a), np.isinf(b)) and np.isfinite(a).any()
    np.testing.assert_allclose(a[np.isfinite(a)], b[np.isfinite(b)], rtol=1e-9)


def test_decode_and_absolute():
    problem = e1()
    lower, upper = problem.bounds
    x = (lower + upper) / 2
    P = problem.decode(x)
    assert P.shape == (12, 3)
    assert np.array_equal(P[0], problem.scenario.start) and np.array_equal(P[-1],
                                                                           problem.scenario.end)
    assert np.array_equal(P[1:-1].ravel(), x)
    A = problem.absolute(P)
    col, row = int(np.floor(P[3, 0] + 0.5)) - 1, int(np.floor(P[3, 1] + 0.5)) - 1
    assert A[3, 2] == P[3, 2] + problem.dem[row, col] and np.array_equal(A[:, :2], P[:, :2])
    assert problem.dem.shape == (344, 403) and problem.name == "e1" and problem.dim == 30


def test_make_problem_refuses_bad_fields():
    with pytest.raises(ValueError, match="unknown field.*'colour'"):
        e1(colour="red")
    with pytest.raises(ValueError, match="'cost' must be one of"):
        e1(cost="fast")
    with pytest.raises(ValueError, match="'backend'"):
        e1(backend="cuda")
    with pytest.raises(ValueError, match="'waypoints'"):
        e1(waypoints=0)
    assert e1(kind="terrain", waypoints=4).dim == 12
    with pytest.raises(ValueError, match="non-finite"):
        e1().evaluate(np.full((2, 30), np.nan))


def test_problem_protocol_and_pickling():
    problem = e1(encoding="spherical")
    assert isinstance(problem, Problem)
    X = np.tile((problem.bounds[0] + problem.bounds[1]) / 2, (4, 1))
    clone = pickle.loads(pickle.dumps(problem))  # joblib workers get a copy
    assert np.array_equal(clone.evaluate(X), problem.evaluate(X))


# ---- golden values on the real scenario-1 DEM ---------------------------------------------------


def plain_cost(points, H, threats, zmin=100.0, zmax=200.0):
    """The reference cost (docs/fidelity.md §P2) written out again, one path, plain Python."""
    def ground(x, y):
        def rnd(v):
            return math.floor(v + 0.5)  # v > 0 here: halves away from zero
        return float(H[rnd(y) - 1][rnd(x) - 1])

    def dist(cx, cy, ax, ay, bx, by):  # clamped projection onto the segment
        vx, vy = bx - ax, by - ay
        L2 = vx * vx + vy * vy
        t = 0.0 if L2 == 0 else max(0.0, min(1.0, ((cx - ax) * vx + (cy - ay) * vy) / L2))
        return math.hypot(cx - (ax + t * vx), cy - (ay + t * vy))

    xs, ys, zs = [p[0] for p in points], [p[1] for p in points], [p[2] for p in points]
    a = [zs[i] + ground(xs[i], ys[i]) for i in range(len(points))]
    n = len(points)
    j1 = sum(math.sqrt((xs[i + 1] - xs[i]) ** 2 + (ys[i + 1] - ys[i]) ** 2 + (a[i + 1] - a[i]) ** 2)
             for i in range(n - 1))
    j2 = 0.0
    for cx, cy, r in threats:
        for i in range(n - 1):
            d = dist(cx, cy, xs[i], ys[i], xs[i + 1], ys[i + 1])
            j2 += 0.0 if d > r + 11 else (math.inf if d < r + 1 else (r + 11) - d)
    j3 = sum(math.inf if z < 0 else abs(z - (zmin + zmax) / 2) for z in zs[1:-1])
    j4 = 0.0
    for i in range(1, n - 1):  # interior point i; segment k joins points k and k+1
        def proj(k):
            return (xs[k + 1] - xs[k], ys[k + 1] - ys[k])
        k_in = i - 1
        while k_in > 0 and proj(k_in) == (0, 0):
            k_in -= 1
        k_out = i
        while k_out < n - 2 and proj(k_out) == (0, 0):
            k_out += 1
        (ux, uy), (vx, vy) = proj(k_in), proj(k_out)
        turning = math.degrees(math.atan2(abs(ux * vy - uy * vx), ux * vx + uy * vy))
        c_in = math.degrees(math.atan2(a[i] - a[i - 1], math.hypot(ux, uy)))
        c_out = math.degrees(math.atan2(a[i + 1] - a[i], math.hypot(vx, vy)))
        j4 += (turning if turning > 45 else 0.0) + \
            (abs(c_out - c_in) if abs(c_out - c_in) > 45 else 0.0)
    return {"J1": j1, "J2": j2, "J3": j3, "J4": j4, "cost": 5 * j1 + j2 + 10 * j3 + j4}


DETOUR = [[289, 100, 150], [311, 104, 145], [414, 132, 150], [490, 204, 152], [517, 239, 150],
          [588, 315, 150], [644, 374, 150], [644, 374, 150], [717, 454, 150], [769, 523, 150]]


def golden_problem(data_dir, backend):
    fields = read_config("s1")
    fields.pop("kind")
    return make_problem(**{**fields, "data_dir": str(data_dir), "backend": backend})


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_golden_straight_line_on_scenario_1(data_dir, backend):
    problem = golden_problem(data_dir, backend)
    s, e = problem.scenario.start, problem.scenario.end
    W = [[s[0] + (e[0] - s[0]) * k / 11, s[1] + (e[1] - s[1]) * k / 11, 150.0]
         for k in range(1, 11)]
    points = [s.tolist(), *W, e.tolist()]
    expected = plain_cost(points, load_dem(data_dir / "ChrismasTerrain.tif"),
                          load_scenario("s1").threats.tolist())
    got = {k: float(v[0]) for k, v in problem.terms(np.ravel(W)).items()}
    assert expected["J2"] == math.inf == got["J2"]  # the straight line crosses threat 3
    for name in ("J1", "J3", "J4"):
        assert got[name] == pytest.approx(expected[name], rel=1e-9), name
    assert got["J3"] == 0.0 and got["J1"] > math.hypot(600, 700)


@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_golden_feasible_detour_on_scenario_1(data_dir, backend):
    problem = golden_problem(data_dir, backend)
    points = [problem.scenario.start.tolist(), *DETOUR, problem.scenario.end.tolist()]
    expected = plain_cost(points, load_dem(data_dir / "ChrismasTerrain.tif"),
                          load_scenario("s1").threats.tolist())
    got = {k: float(v[0]) for k, v in problem.terms(np.ravel(DETOUR)).items()}
    for name in ("J1", "J2", "J3", "J4", "cost"):
        assert math.isfinite(expected[name])
        assert got[name] == pytest.approx(expected[name], rel=1e-9), name
    assert 0 < got["J2"] < 50 and got["J3"] == 7.0
    assert got["cost"] == pytest.approx(5243.16875634, rel=1e-9)  # recorded regression value
