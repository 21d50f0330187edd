"""The façade cost (problems/facade): hand-computed coverage, overlap, collisions, safety, J_s.

Hand configurations use theta = 45 degrees (tan = 1, to float precision), so a UAV at
distance x = 5 and height z sees the band [z - 5, z + 5]; H_b = 30, mu = 0.15, d_max = 15.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import yaml

from uavbench.paths import configs_dir
from uavbench.problems import PROBLEMS
from uavbench.problems.base import Problem
from uavbench.problems.facade import (
    FacadePlayerProblem,
    FacadeScene,
    cost,
    initial_paths,
    rival_waypoints,
)

CONFIGS = configs_dir()
K = 9


def scene(**changes) -> FacadeScene:
    return FacadeScene(**{"fov_half_angle": 45.0, **changes})


def formation(*uavs: tuple[float, float, float]) -> np.ndarray:
    """(1, M, K, 3): each UAV at the same (x, y, z) at all K waypoints."""
    return np.tile(np.array(uavs, dtype=np.float64)[None, :, None, :], (1, 1, K, 1))


def per_waypoint(terms: dict[str, np.ndarray]) -> tuple[float, float]:
    return float(terms["coverage"][0]) / K, float(terms["overlap"][0]) / K


# ---- coverage and overlap, eqs. 30-32 -----------------------------------------------------

STACKED = ((5, 10, 5), (5, 10, 15), (5, 10, 25))        # bands [0,10] [10,20] [20,30]
GAP = ((5, 10, 5), (5, 10, 16), (5, 10, 25))            # [0,10] [11,21] [20,30]
BEYOND_TOP = ((5, 10, 5), (5, 10, 15), (20, 10, 25))    # UAV3 beyond d_max
BEYOND_MIDDLE = ((5, 10, 5), (20, 10, 15), (5, 10, 25))  # UAV2 beyond d_max
SAME_ALTITUDE = ((5, 10, 15), (5, 20, 15), (5, 10, 25))  # [10,20] twice, [20,30]


@pytest.mark.parametrize("uavs, no_coverage, coverage, intended, printed", [
    # exact cover: H_c = 30; each of UAV2, UAV3 overlaps 0 instead of 1.5 (intended), and the
    # printed form adds |1.5 - 0| for m = 1 too
    (STACKED, "skip", 0.0, 3.0, 4.5),
    # a 1 m gap between UAV1 and UAV2, a 1 m overlap of UAV2 and UAV3: H_c = 10 + 10 + 9;
    # intended |1.5 - (10 - 11)| + |1.5 - (21 - 20)|; printed 1.5 + |1.5 - 1| + |1.5 - 0|
    (GAP, "skip", 1.0, 3.0, 3.5),
    # UAV3 out of range: skip leaves it out of the chain; zero (eq. 31 printed) keeps a
    # [0, 0] band on top: intended adds |0 - (20 - 0)|, printed adds |0 - max(0 - 20, 0)|
    (BEYOND_TOP, "skip", 10.0, 1.5, 3.0),
    (BEYOND_TOP, "zero", 10.0, 21.5, 3.0),
    # UAV2 out of range between the others: skip chains [0,10] to [20,30] directly;
    # zero puts [0,0] between them (intended |0 - 10| + |1.5 + 20|, printed 1.5 + 0 + 18.5)
    (BEYOND_MIDDLE, "skip", 10.0, 11.5, 10.0),
    (BEYOND_MIDDLE, "zero", 10.0, 31.5, 20.0),
    # two UAVs at one altitude: the second adds no coverage, overlaps fully (|1.5 - 10|)
    (SAME_ALTITUDE, "skip", 10.0, 10.0, 11.5),
])
def test_coverage_and_both_overlap_forms_by_hand(uavs, no_coverage, coverage, intended, printed):
    W = formation(*uavs)
    for form, expected in (("intended", intended), ("printed", printed)):
        terms = cost.cooperative_terms(scene(overlap=form, no_coverage=no_coverage), W)
        assert per_waypoint(terms) == pytest.approx((coverage, expected), abs=1e-9)
        assert terms["collisions"][0] == 0


def test_the_printed_overlap_rewards_a_gap_the_intended_one_does_not():
    # the reason for the default (docs/fidelity.md §N6): printed eq. 32 costs the gap less
    # than exact tiling
    printed, intended = scene(overlap="printed"), scene(overlap="intended")
    gap, stacked = formation(*GAP), formation(*STACKED)
    assert cost.cooperative_terms(printed, gap)["overlap"][0] < \
        cost.cooperative_terms(printed, stacked)["overlap"][0]
    assert cost.cooperative_terms(intended, gap)["overlap"][0] == pytest.approx(
        cost.cooperative_terms(intended, stacked)["overlap"][0])


def test_coverage_stops_at_the_building_top_and_at_the_ground():
    # one UAV, band [23, 33]: eq. 30 counts min(33, H_b) - max(23, 0) = 7; a second band
    # [-2, 8] counts from h_u_0 = 0: 8
    W = formation((5, 10, 28), (5, 30, 3))
    terms = cost.cooperative_terms(scene(), W)
    assert per_waypoint(terms)[0] == pytest.approx(30 - 7 - 8)


def test_coverage_does_not_depend_on_the_uav_order():
    rng = np.random.default_rng(1)
    W = np.stack([rng.uniform((0, 0, 1), (15, 100, 34), (K, 3)) for _ in range(3)])[None]
    W[0, :, :, 1] = np.array([0.0, 40.0, 80.0])[:, None]  # far apart: no collisions
    reference = cost.cooperative_terms(scene(), W)
    for order in ([2, 0, 1], [1, 2, 0]):
        permuted = cost.cooperative_terms(scene(), W[:, order])
        for name in ("coverage", "overlap"):
            assert permuted[name][0] == pytest.approx(reference[name][0], rel=1e-12)


def test_the_wider_fov_of_the_default_scene_matches_eq_31():
    h_l, h_u, covered = cost.coverage_bands(FacadeScene(), formation((10, 0, 15), (15.5, 0, 5)))
    t = math.tan(math.radians(30))
    assert h_l[0, 0, 0] == pytest.approx(15 - 10 * t) and h_u[0, 0, 0] == pytest.approx(15 + 10 * t)
    assert covered[0, 0, 0] and not covered[0, 1, 0]  # 15.5 m > d_max = 15 m


# ---- inter-vehicle collisions, eqs. 33-34 -------------------------------------------------


def test_two_uavs_closer_than_d_safe_make_the_cooperative_cost_infinite():
    s = scene()
    W = formation((5, 10, 5), (5, 10, 15), (5, 10, 25))
    W[0, 1, 4] = W[0, 0, 4] + np.array([1.0, 1.0, 1.0])   # sqrt(3) < 2 m at k = 5
    terms = cost.cooperative_terms(s, W)
    assert terms["collisions"][0] == 1
    assert math.isinf(cost.cooperative_cost(s, terms)[0])
    W[0, 1, 4] = W[0, 0, 4] + np.array([1.2, 1.2, 1.2])   # 2.08 m: no collision
    terms = cost.cooperative_terms(s, W)
    assert terms["collisions"][0] == 0 and math.isfinite(cost.cooperative_cost(s, terms)[0])


def test_a_collision_with_a_rival_makes_the_players_cost_infinite():
    s = FacadeScene()
    rivals = rival_waypoints(initial_paths(s), 0)
    problem = FacadePlayerProblem(s, 0, rivals)
    x = s.straight_line(0).copy()
    x[:, 0] = 5.0                       # clear of the cylinders at x = 10 and 20
    assert math.isfinite(problem.evaluate(x.ravel())[0])
    x[3] = rivals[0, 3] + [0.0, 0.0, 1.5]   # 1.5 m under UAV2's waypoint 4
    assert problem.terms(x.ravel())["collisions"][0] == 1
    assert math.isinf(problem.evaluate(x.ravel())[0])


# ---- obstacles with a finite height, eqs. 23-24 -------------------------------------------

ONE_CYLINDER = ((10.0, 20.0, 3.0, 10.0),)   # reach r_u + R = 3.5 m, top at 10 m


@pytest.mark.parametrize("a, b, hits", [
    ((10, 10, 11), (10, 30, 11), False),    # level, over the top
    ((10, 10, 9), (10, 30, 9), True),       # level, below the top
    ((10, 10, 5), (10, 30, 15), True),      # climbing: z in (8.25, 11.75) over the disc
    ((10, 10, 12), (10, 30, 20), False),    # climbing: lowest z over the disc 14.6
    ((10, 10, 30), (10, 30, 0), True),      # descending: 9.75 at y = 23.5
    ((10, 10, 30), (10, 30, 4), False),     # ends below the top, but outside the disc
    ((13.5, 10, 5), (13.5, 30, 5), False),  # tangent: distance 3.5 is not < 3.5
    ((13.4, 10, 5), (13.4, 30, 5), True),
    ((10, 0, 5), (10, 16, 5), False),       # stops 0.5 m short of the disc
    ((10, 0, 5), (10, 17, 5), True),
    ((11, 20, 0), (11, 20, 20), True),      # vertical, inside the disc
    ((14, 20, 0), (14, 20, 20), False),     # vertical, outside
    ((11, 20, 5), (11, 20, 5), True),       # a zero-length segment inside, below the top
    ((11, 20, 12), (11, 20, 12), False),    # ... above the top
])
def test_segment_against_a_cylinder_of_finite_height(a, b, hits):
    s = FacadeScene(obstacles=ONE_CYLINDER, starts=((5, 1, 5),) * 3, targets=((5, 99, 5),) * 3)
    P = np.array([[a, b]], dtype=np.float64)
    assert bool(cost.segment_hits(s, P)[0, 0, 0]) is hits


# ---- the single-UAV cost J_s, eqs. 22-28 --------------------------------------------------


def test_a_straight_level_path_at_the_desired_altitude_costs_its_length():
    s = FacadeScene()   # h_bar = (1 + 34) / 2 = 17.5; obstacles at x = 10, 20 are 5 m away
    P = np.stack([np.full(K + 2, 5.0), np.linspace(0, 100, K + 2), np.full(K + 2, 17.5)],
                 axis=1)[None]
    terms = cost.single_terms(s, P)
    assert {k: float(v[0]) for k, v in terms.items()} == pytest.approx(
        {"travel": 100.0, "safety": 0.0, "altitude": 0.0, "smoothness": 0.0}, abs=1e-9)
    assert cost.single_cost(s, terms)[0] == pytest.approx(100.0)


def test_turn_climb_and_altitude_by_hand():
    s = FacadeScene()
    # a right-angle turn at (10, 0, 5), then a vertical climb out of (10, 10, 5): the vertical
    # segment has no projection and none later to borrow, so its turn is 0 and its climb pi/2
    P = np.array([[[0, 0, 5], [10, 0, 5], [10, 10, 5], [10, 10, 15]]], dtype=np.float64)
    terms = cost.single_terms(s, P)
    assert terms["travel"][0] == pytest.approx(30.0)
    assert terms["smoothness"][0] == pytest.approx(math.pi / 2 + math.pi / 2)
    assert terms["altitude"][0] == pytest.approx(2 * 12.5)   # |5 - 17.5| at both waypoints
    w = s.weights
    assert cost.single_cost(s, terms)[0] == pytest.approx(
        w[1] * 30.0 + w[2] * 25.0 + w[3] * math.pi)


def test_a_vertical_segment_borrows_its_neighbours_projections():
    # climb of 3 m in place between two level 10 m legs: no turning; the climbs borrow the
    # next (out of waypoint 1) and the previous (into waypoint 2) projection: 2 atan(0.3)
    P = np.array([[[0, 0, 5], [10, 0, 5], [10, 0, 8], [20, 0, 8]]], dtype=np.float64)
    assert cost.smoothness_cost(FacadeScene(), np.diff(P, axis=1))[0] == pytest.approx(
        2 * math.atan(0.3))


def test_leaving_the_altitude_band_is_infeasible():
    P = np.array([[[5, 0, 5], [5, 50, 0.5], [5, 100, 5]]], dtype=np.float64)
    assert math.isinf(cost.single_terms(FacadeScene(), P)["altitude"][0])


# ---- the Problem ----------------------------------------------------------------------------


def test_player_problem_follows_the_batched_contract():
    s = FacadeScene()
    problem = FacadePlayerProblem(s, 1, rival_waypoints(initial_paths(s), 1))
    assert isinstance(problem, Problem) and problem.name == "facade/uav2"
    lower, upper = problem.bounds
    assert problem.dim == 27 and lower.shape == upper.shape == (27,)
    assert np.array_equal(lower[:3], [0, 0, 0]) and np.array_equal(upper[:3], [30, 100, 35])
    X = np.random.default_rng(0).uniform(lower, upper, (7, 27))
    f = problem.evaluate(X)
    assert f.shape == (7,) and f.dtype == np.float64
    terms = problem.terms(X)
    assert set(terms) == set(cost.TERMS) and all(v.shape == (7,) for v in terms.values())
    np.testing.assert_array_equal(f, cost.total_cost(s, terms))
    path = problem.decode(X[0])
    assert path.shape == (11, 3)
    np.testing.assert_array_equal(path[0], s.starts[1])
    np.testing.assert_array_equal(path[-1], s.targets[1])
    np.testing.assert_array_equal(path[1:-1].ravel(), X[0])


def test_a_rival_path_of_the_wrong_shape_is_refused():
    s = FacadeScene()
    expected = r"facade.rivals: .*\(M-1, K, 3\) = \(2, 9, 3\), got \(3, 9, 3\)"
    with pytest.raises(ValueError, match=expected):
        FacadePlayerProblem(s, 0, initial_paths(s))
    problem = FacadePlayerProblem(s, 0, rival_waypoints(initial_paths(s), 0))
    with pytest.raises(ValueError, match="facade.rivals"):
        problem.with_rivals(np.zeros((2, 8, 3)))
    with pytest.raises(ValueError, match="facade.player"):
        FacadePlayerProblem(s, 3, rival_waypoints(initial_paths(s), 0))


def test_with_rivals_returns_a_new_problem_and_rivals_are_read_only():
    s = FacadeScene()
    rivals = rival_waypoints(initial_paths(s), 0)
    problem = FacadePlayerProblem(s, 0, rivals)
    moved = problem.with_rivals(rivals + [0.0, 0.0, 1.0])
    assert moved is not problem and moved.player == 0
    assert np.array_equal(problem.rivals, rivals)
    assert np.array_equal(moved.rivals, rivals + [0.0, 0.0, 1.0])
    with pytest.raises(ValueError):
        problem.rivals[0, 0, 0] = 1.0


def test_the_config_file_states_the_scene_defaults_and_builds_the_registry_problem():
    config = yaml.safe_load((CONFIGS / "problem" / "facade.yaml").read_text())
    assert FacadeScene.from_config(config) == FacadeScene()
    assert FacadeScene.from_config(FacadeScene().to_config()) == FacadeScene()
    problem = PROBLEMS["facade"].build(**{k: v for k, v in config.items() if k != "kind"})
    assert isinstance(problem, FacadePlayerProblem) and problem.player == 0


@pytest.mark.parametrize("changes, message", [
    ({"overlap": "both"}, r"overlap: expected one of \['intended', 'printed'\]"),
    ({"no_coverage": "none"}, "no_coverage: expected one of"),
    ({"fov_half_angle": 90}, r"fov_half_angle: expected a number in \(0.0, 90.0\)"),
    ({"starts": ((10, 1, 5), (10, 1, 15))}, "starts: expected one point per UAV"),
    ({"starts": ((10, 1, 5), (10, 1, 15), (10, 1, 50))}, "outside the operational space"),
    ({"starts": ((10, 20, 5), (10, 1, 15), (10, 1, 25))}, "inside obstacle 0"),
    ({"altitude_band": (20, 10)}, "altitude_band"),
    ({"obstacles": ((1, 2, 3),)}, r"obstacles\[0\] \(x, y, radius, height\): expected 4"),
    ({"weights": (1, 1, -1, 0)}, "weights"),
])
def test_bad_scene_fields_are_refused_with_the_field_named(changes, message):
    with pytest.raises(ValueError, match=message):
        FacadeScene(**changes)


def test_an_unknown_config_field_is_refused():
    with pytest.raises(ValueError, match=r"problem.facade: unknown field\(s\) \['theta'\]"):
        FacadeScene.from_config({"kind": "facade", "theta": 30})
