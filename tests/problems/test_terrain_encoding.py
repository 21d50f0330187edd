"""Cartesian and spherical encodings: bounds, decoding, the clip-as-you-go rule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from uavbench.problems.terrain.encoding import Cartesian, Spherical, make_encoding

S1_START, S1_END = np.array([200.0, 100.0, 150.0]), np.array([800.0, 800.0, 150.0])


def test_cartesian_bounds_and_decoding():
    enc = Cartesian(ncols=1045, nrows=879, z_bounds=(100.0, 200.0), waypoints=10)
    lower, upper = enc.bounds
    assert enc.dim == 30 and lower.shape == upper.shape == (30,)
    assert lower[:3].tolist() == [1.0, 1.0, 100.0] and upper[-3:].tolist() == [1045.0, 879.0, 200.0]
    X = np.arange(60, dtype=float).reshape(2, 30)
    W = enc.decode_swarm(X)
    assert W.shape == (2, 10, 3) and W[1, 2].tolist() == [36.0, 37.0, 38.0]
    assert np.array_equal(enc.encode(W), X)


def test_spherical_bounds_follow_the_reference():
    enc = Spherical(start=S1_START, end=S1_END, ncols=1045, nrows=879, z_bounds=(100.0, 200.0))
    lower, upper = enc.bounds
    phi0 = math.atan2(700.0, 600.0)
    r_max = 2.0 * math.sqrt(600.0**2 + 700.0**2) / 10
    assert lower[:3] == pytest.approx([0.0, -math.pi / 4, phi0 - math.pi / 4], abs=1e-15)
    assert upper[-3:] == pytest.approx([r_max, math.pi / 4, phi0 + math.pi / 4], abs=1e-12)
    # r_max uses the 3-D norm with z above ground (SPSO_MAIN.m: norm(start - end))
    tilted = Spherical(start=np.array([0.0, 0.0, 150.0]), end=np.array([30.0, 0.0, 190.0]),
                       ncols=100, nrows=100, z_bounds=(100.0, 200.0), waypoints=5)
    assert tilted.r_max == pytest.approx(2 * 50.0 / 5)


def test_spherical_clips_each_coordinate_before_the_next_step():
    enc = Spherical(start=np.array([5.0, 5.0, 150.0]), end=np.array([9.0, 9.0, 150.0]),
                    ncols=10, nrows=10, z_bounds=(100.0, 200.0), waypoints=2)
    # segment 1: r 8 heading phi = pi/2 (x uses sin: +x) and climbing psi = pi/4
    # segment 2: r 3 heading -pi/2 (-x), psi = -pi/4
    X = np.array([[8.0, math.pi / 4, math.pi / 2, 3.0, -math.pi / 4, -math.pi / 2]])
    W = enc.decode_swarm(X)[0]
    h1, h2 = 8 * math.cos(math.pi / 4), 3 * math.cos(math.pi / 4)
    # x: 5 + 5.657 = 10.657 -> clipped to 10; then 10 - 2.121 (from the clipped value)
    assert W[0, 0] == 10.0 and W[1, 0] == pytest.approx(10.0 - h2)
    # y: cos(pi/2) ~ 0: stays at 5
    assert W[:, 1] == pytest.approx([5.0 + h1 * math.cos(math.pi / 2), 5.0], abs=1e-12)
    # z: 150 + 5.657; then - 2.121
    assert W[:, 2] == pytest.approx([150.0 + 8 * math.sin(math.pi / 4),
                                     150.0 + 8 * math.sin(math.pi / 4) - 3 * math.sin(math.pi / 4)])
    # z clipped at 200, and the next step starts from 200
    enc_z = Spherical(start=np.array([5.0, 5.0, 195.0]), end=np.array([9.0, 9.0, 150.0]),
                      ncols=10, nrows=10, z_bounds=(100.0, 200.0), waypoints=2)
    Wz = enc_z.decode_swarm(np.array([[20.0, math.pi / 2, 0.0, 4.0, -math.pi / 2, 0.0]]))[0]
    assert Wz[:, 2].tolist() == [200.0, 196.0]


def test_spherical_quirk_and_its_switch():
    kw = dict(start=np.array([5.0, 5.0, 150.0]), end=np.array([9.0, 9.0, 150.0]), ncols=100,
              nrows=100, z_bounds=(100.0, 200.0), waypoints=1)
    X = np.array([[2.0, 0.0, 0.0]])  # phi = 0: the reference steps along +y
    assert Spherical(**kw).decode_swarm(X)[0, 0, :2] == pytest.approx([5.0, 7.0])
    assert Spherical(**kw, azimuth_from_y=False).decode_swarm(X)[0, 0, :2] == \
        pytest.approx([7.0, 5.0])


def test_spherical_swarm_decoding_equals_row_by_row():
    enc = Spherical(start=S1_START, end=S1_END, ncols=1045, nrows=879, z_bounds=(100.0, 200.0))
    lower, upper = enc.bounds
    rng = np.random.default_rng(3)
    X = lower + (upper - lower) * rng.random((7, 30)) * 3 - (upper - lower)  # force clipping
    W = enc.decode_swarm(X)
    for i in range(7):
        assert np.array_equal(W[i], enc.decode_swarm(X[i])[0])
    assert (W[..., 0] >= 1).all() and (W[..., 0] <= 1045).all()
    assert (W[..., 2] >= 100).all() and (W[..., 2] <= 200).all()


def test_bad_encoding_input():
    with pytest.raises(ValueError, match="encoding.*cartesian.*spherical"):
        make_encoding("polar", S1_START, S1_END, (879, 1045), (100.0, 200.0))
    enc = make_encoding("cartesian", S1_START, S1_END, (879, 1045), (100.0, 200.0))
    with pytest.raises(ValueError, match=r"\(N, 30\)"):
        enc.decode_swarm(np.zeros((2, 29)))
    with pytest.raises(ValueError, match="angle_range"):
        Spherical(start=S1_START, end=S1_END, ncols=10, nrows=10, z_bounds=(1.0, 2.0),
                  angle_range=0.0)
