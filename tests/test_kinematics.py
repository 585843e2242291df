"""Kinematics through the Python API against independent references."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad
from scipy.spatial.transform import Rotation

import continuum_nav as cn

ROBOT = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
LIM = 0.015

qs = st.lists(st.floats(-LIM, LIM), min_size=9, max_size=9).map(np.array)
scales = st.sampled_from([1.0, 1e-4, 1e-8, 0.0])


def fd_jacobian(q, sigma, h=1e-6):
    cols = []
    for k in range(9):
        dq = np.zeros(9)
        dq[k] = h
        cols.append((ROBOT.position(q + dq, sigma) - ROBOT.position(q - dq, sigma)) / (2 * h))
    return np.stack(cols, axis=1)


@settings(max_examples=150, deadline=None)
@given(qs, scales, st.floats(0.0, 3.0))
def test_jacobian_matches_finite_differences(q, scale, sigma):
    q = q * scale
    j = ROBOT.jacobian(q, sigma)
    assert j.shape == (3, 9)
    np.testing.assert_allclose(j, fd_jacobian(q, sigma), atol=1e-6 * max(1.0, np.abs(j).max()))


def test_batched_queries_match_single_ones():
    q = np.array([0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003])
    sig = np.linspace(0, 3, 16)
    P = ROBOT.position(q, sig)
    J = ROBOT.jacobian(q, sig)
    T = ROBOT.pose(q, sig)
    assert P.shape == (16, 3) and J.shape == (16, 3, 9) and T.shape == (16, 4, 4)
    for k, s in enumerate(sig):
        np.testing.assert_array_equal(P[k], ROBOT.position(q, float(s)))
        np.testing.assert_array_equal(J[k], ROBOT.jacobian(q, float(s)))
        np.testing.assert_array_equal(T[k, :3, 3], P[k])
    np.testing.assert_allclose(ROBOT.tangent(q, sig), T[:, :3, 2])
    np.testing.assert_allclose(ROBOT.tips(q), ROBOT.position(q, np.array([1.0, 2.0, 3.0])))


@settings(max_examples=60, deadline=None)
@given(st.floats(1e-4, 2.0), st.floats(-np.pi, np.pi), st.floats(0.07, 0.13))
def test_single_arc_closed_form_and_scipy_rotation(theta, phi, s):
    robot = cn.Robot.uniform(segments=1, length=0.1, tendon_offset=0.01, radius=0.01, tendon_min=-0.05, tendon_max=0.05)
    q = robot.tendons(np.array([[theta / s, phi, s]]))
    T = robot.pose(q, 1.0)
    k = s / theta
    expect = k * np.array([np.cos(phi) * (1 - np.cos(theta)), np.sin(phi) * (1 - np.cos(theta)), np.sin(theta)])
    np.testing.assert_allclose(T[:3, 3], expect, atol=1e-14)
    R = Rotation.from_euler("ZYZ", [phi, theta, -phi]).as_matrix()
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-13)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-LIM, LIM), min_size=3, max_size=3).map(np.array))
def test_tendon_path_length_identity(q):
    """Each tendon (the backbone offset by d at angle t_j) has length exactly L + q_j."""
    robot = cn.Robot.uniform(segments=1, length=0.1, tendon_offset=0.01, radius=0.01)

    def point(x, j):
        T = robot.pose(q, float(x))
        t = 2 * np.pi * j / 3
        return T[:3, 3] + 0.01 * T[:3, :3] @ np.array([np.cos(t), np.sin(t), 0.0])

    def speed(xi, j, h=1e-7):
        # One-sided differences so the integral spans the whole segment [0, 1].
        a, b = (xi, xi + h) if xi < 0.5 else (xi - h, xi)
        return np.linalg.norm(point(b, j) - point(a, j)) / h

    for j in range(3):
        length, _ = quad(speed, 0.0, 1.0, args=(j,), epsabs=1e-11)
        assert length == pytest.approx(0.1 + q[j], abs=1e-7)


@settings(max_examples=100, deadline=None)
@given(qs)
def test_config_round_trip_and_orthonormal(q):
    np.testing.assert_allclose(ROBOT.tendons(ROBOT.config(q)), q, atol=1e-15)
    R = ROBOT.pose(q, np.linspace(0, 3, 7))[:, :3, :3]
    np.testing.assert_allclose(R @ R.transpose(0, 2, 1), np.broadcast_to(np.eye(3), R.shape), atol=1e-13)
    np.testing.assert_allclose(np.linalg.det(R), 1.0, atol=1e-13)


def test_continuity_through_straight():
    d = np.array([1.0, -0.5, -0.5, 0.2, 0.3, -0.5, 0.0, 0.4, -0.4])
    j0 = ROBOT.jacobian(np.zeros(9), 3.0)
    for eps in [1e-4, 1e-7, 1e-10, 1e-13]:
        j = ROBOT.jacobian(eps * d, 3.0)
        assert np.isfinite(j).all()
        assert np.abs(j - j0).max() < 1e5 * eps + 1e-12
        assert np.linalg.norm(ROBOT.position(eps * d, 3.0) - [0, 0, 0.3]) < 100 * eps


def test_conventions():
    # Shortening tendon 0 bends toward +x; arc length is L + mean(q).
    q = np.array([-0.006, 0.003, 0.003, 0, 0, 0, 0, 0, 0])
    assert ROBOT.tips(q)[0][0] > 0
    cfg = ROBOT.config(q + 0.003)
    assert cfg[0, 2] == pytest.approx(0.103)
    assert abs(cfg[1, 0]) < 1e-12
    assert ROBOT.backbone(q, points_per_segment=5).shape == (16, 3)
    assert ROBOT.backbone(np.stack([q, q]), points_per_segment=5).shape == (2, 16, 3)
    assert ROBOT.tips(np.stack([q, q, q])).shape == (3, 3, 3)


def test_per_segment_constructor():
    r = cn.Robot([dict(length=0.1, tendon_offset=0.01, radius=0.012), dict(length=0.08, tendon_offset=0.008, radius=0.01, tendon_min=-0.01, tendon_max=0.01)])
    assert r.n_segments == 2 and r.lengths.tolist() == [0.1, 0.08]
    assert r.tendon_limits[3].tolist() == [-0.01, 0.01]
    np.testing.assert_allclose(r.tips(np.zeros(6))[-1], [0, 0, 0.18])


@pytest.mark.parametrize(
    "call, match",
    [
        (lambda: ROBOT.position(np.zeros(8), 1.0), r"^q: expected shape \(9,\)"),
        (lambda: ROBOT.position(np.full(9, np.nan), 1.0), r"^q: expected finite"),
        (lambda: ROBOT.position(np.zeros(9), 3.5), r"^sigma: expected a body coordinate in \[0, 3\]"),
        (lambda: ROBOT.jacobian(np.zeros(9), np.array([0.5, -1.0])), r"^sigma:"),
        (lambda: ROBOT.tendons(np.zeros((2, 3))), r"^config: expected shape \(3, 3\)"),
        (lambda: cn.Robot.uniform(segments=3, length=-0.1), r"length: expected a positive"),
        (lambda: cn.Robot.uniform(segments=3, tendon_offset=0.0), r"tendon_offset: expected a positive"),
        (lambda: cn.Robot.uniform(segments=0), r"^segments: expected a count in \[1, 100\]"),
        (lambda: cn.Robot([dict(length=0.1, tendon_offset=0.01, radius=0.01, colour=1)]), r'unknown key "colour"'),
        (lambda: ROBOT.position("abc", 1.0), r"^q: expected an array of real numbers"),
    ],
)
def test_bad_input_names_the_argument(call, match):
    with pytest.raises(ValueError, match=match):
        call()
