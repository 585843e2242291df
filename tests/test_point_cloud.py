"""Point clouds through the Python API: the index built once per cloud answers like the merged
cloud, voxel down-sampling states its clearance bound and keeps to it, bad input names the
argument."""

from __future__ import annotations

import numpy as np
import pytest

import continuum_nav as cn

ROBOT = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
Q = np.array([0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003])


def _surface(n: int, center, radius: float, seed: int) -> np.ndarray:
    d = np.random.default_rng(seed).normal(size=(n, 3))
    return np.asarray(center) + radius * d / np.linalg.norm(d, axis=1, keepdims=True)


def test_several_clouds_command_like_their_merge():
    a = _surface(3000, (0.035, 0.0, 0.15), 0.02, 0)
    b = _surface(2000, (-0.03, 0.02, 0.22), 0.015, 1)
    nav = lambda: cn.Navigator(ROBOT, goal=(0.05, 0.0, 0.25))  # noqa: E731
    u_split, info_split = nav().command_info(Q, [cn.PointCloud(a), cn.PointCloud(b)])
    u_merged, info_merged = nav().command_info(Q, cn.PointCloud(np.concatenate([a, b])))
    assert info_merged["barriers"] > 0, "the cloud is within the barrier distance"
    np.testing.assert_array_equal(u_split, u_merged)
    assert info_split["barriers"] == info_merged["barriers"]


def test_voxel_downsampling_keeps_to_its_stated_bound():
    pts = _surface(20000, (0.0, 0.0, 0.2), 0.03, 2)
    h = 0.004
    cloud = cn.PointCloud(pts, voxel_size=h)
    assert cloud.clearance_error == pytest.approx(np.sqrt(3) / 2 * h, rel=1e-15)
    kept = cloud.points
    assert 0 < len(cloud) < len(pts)
    # brute force, independent of the index: every original point near a kept one and back
    d = np.linalg.norm(pts[:, None, :] - kept[None, ::7, :], axis=2).min(axis=0)
    assert d.max() <= cloud.clearance_error * (1 + 1e-12)
    d = np.linalg.norm(pts[::13, None, :] - kept[None, :, :], axis=2).min(axis=1)
    assert d.max() <= cloud.clearance_error * (1 + 1e-12)
    assert cn.PointCloud(pts).clearance_error == 0.0


@pytest.mark.parametrize("voxel", [0.0, -1.0, float("nan")])
def test_bad_voxel_size_names_the_argument(voxel):
    with pytest.raises(ValueError, match="^voxel_size: expected"):
        cn.PointCloud(np.zeros((4, 3)), voxel_size=voxel)


@pytest.mark.parametrize("voxel", [True, "1", 1j])
def test_a_voxel_size_of_the_wrong_type_is_a_type_error_naming_it(voxel):
    with pytest.raises(TypeError, match="^voxel_size: expected a real number"):
        cn.PointCloud(np.zeros((4, 3)), voxel_size=voxel)
