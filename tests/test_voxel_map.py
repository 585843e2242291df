"""cn.VoxelMap: the core's camera map fed with depth images from outside the simulator (as a ROS
camera gives them: z-depths, CameraInfo intrinsics, the optical frame's pose). The depth images
here are rendered independently (ray-sphere intersection in numpy), not by the simulator's camera."""

from __future__ import annotations

import continuum_nav as cn
import numpy as np
import pytest

W, H, F = 160, 120, 200.0
CX, CY = 79.1, 60.8  # off-centre principal point, ROS convention (pixel centres at integers)
CAMERA = {"position": [0.0, 0.0, -0.3], "orientation": [1.0, 0.0, 0.0, 0.0], "fx": F, "fy": F * 1.02, "cx": CX, "cy": CY, "max_range": 1.0}
SPHERE = (np.zeros(3), 0.02)


def render(center: np.ndarray, radius: float) -> np.ndarray:
    """(H, W) z-depths [m] of one sphere seen by CAMERA (optical frame = world axes), +inf elsewhere."""
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    rays = np.stack([(u - CX) / CAMERA["fx"], (v - CY) / CAMERA["fy"], np.ones_like(u)], axis=-1)
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    o = np.asarray(CAMERA["position"]) - center
    b = rays @ o
    disc = b * b - (o @ o - radius * radius)
    t = -b - np.sqrt(np.where(disc > 0, disc, np.nan))
    depth = t * rays[..., 2]
    return np.where(np.isfinite(depth), depth, np.inf)


def body_behind() -> np.ndarray:
    """(K, 4) balls of a short body segment behind the sphere, hidden from the camera by it."""
    z = np.linspace(0.045, 0.07, 6)
    return np.column_stack([np.zeros((6, 2)), z, np.full(6, 0.005)])


def test_the_hidden_back_of_a_sphere_is_kept_as_unknown_and_the_seen_front_as_occupied() -> None:
    m = cn.VoxelMap({"voxel": 0.002})
    depth = render(*SPHERE)
    body = body_behind()
    for k in range(3):
        stats = m.integrate([{**CAMERA, "depth": depth}], body, 0.1 * k)
    assert stats["hits"] > 100 and stats["exported"] > 0
    occupied, unknown = m.counts
    assert occupied > 100 and unknown > 100
    # from the body ball nearest the sphere: the true clearance to the sphere's unseen back is 20 mm
    p = body[0, :3]
    true = np.linalg.norm(p - SPHERE[0]) - SPHERE[1]
    d, q = m.closest(p)
    voxel_half_diag = np.sqrt(3) * 0.002 / 2
    assert d <= true + voxel_half_diag + 0.002, (d, true)  # the back is there, within a voxel and a pixel footprint
    assert d >= true - 0.008, (d, true)  # and not grown past the mirror bound's margins
    # control: the frame's own points (its front surface only) leave that side open by > 20 mm
    u, v = np.meshgrid(np.arange(W, dtype=float), np.arange(H, dtype=float))
    seen = np.isfinite(depth)
    pts = np.column_stack([(u[seen] - CX) / CAMERA["fx"] * depth[seen], (v[seen] - CY) / CAMERA["fy"] * depth[seen], depth[seen]])
    pts += np.asarray(CAMERA["position"])
    assert np.linalg.norm(pts - p, axis=1).min() > true + 0.02
    cloud = m.cloud
    assert isinstance(cloud, cn.PointCloud) and len(cloud) == stats["exported"]
    vel, unc = cloud.motion
    assert vel.shape == (len(cloud), 3) and (unc >= 0).all()


def test_frames_without_readings_keep_what_was_seen_and_ranges_follow_the_intrinsics() -> None:
    m = cn.VoxelMap()
    body = body_behind()
    m.integrate([{**CAMERA, "depth": render(*SPHERE)}], body, 0.0)
    before = m.counts
    # the camera goes blind (no readings): nothing is carved, the cells persist
    m.integrate([{**CAMERA, "depth": np.full((H, W), np.nan)}], body, 0.1)
    assert m.counts == before
    # every occupied cell of a wall rendered at 0.5 m depth lies at that depth (rays through cx, cy, fx, fy)
    wall = cn.VoxelMap()
    wall.integrate([{**CAMERA, "depth": np.full((H, W), 0.5)}], np.array([[0.0, 0.0, 0.19, 0.01]]), 0.0)
    d, q = wall.closest([0.0, 0.0, 0.19])
    assert abs(q[2] - 0.2) <= 0.002 and d <= 0.0 + 0.01 + 0.002


def test_bad_frames_and_settings_name_what_is_wrong() -> None:
    m = cn.VoxelMap()
    body = body_behind()
    ok = {**CAMERA, "depth": render(*SPHERE)}
    cases = [
        ([{**ok, "cx": 500.0}], ValueError, r"frames\[0\]\.cx: expected a principal point inside the image"),
        ([{**ok, "fy": -1.0}], ValueError, r"frames\[0\]\.fy: expected"),
        ([{**ok, "depth": -np.ones((H, W))}], ValueError, r"frames\[0\]\.depth: expected depths >= 0"),
        ([{**ok, "depth": np.ones(5)}], ValueError, r"frames\[0\]\.depth: expected shape \(H, W\)"),
        ([{**ok, "orientation": [0.0, 0.0, 0.0, 0.0]}], ValueError, r"frames\[0\]\.orientation: expected a non-zero"),
        ([{**ok, "lens": 1}], ValueError, r"frames\[0\]\.lens: unknown key"),
        ([{k: v for k, v in ok.items() if k != "fx"}], ValueError, r"frames\[0\]\.fx: missing"),
        ([{**ok, "fx": True}], TypeError, r"frames\[0\]\.fx: expected a real number, got a bool"),
        ([], ValueError, r"frames: expected at least one frame"),
        ("frame", TypeError, r"frames: expected a list"),
    ]
    for frames, kind, pattern in cases:
        with pytest.raises(kind, match=pattern):
            m.integrate(frames, body, 0.0)
    with pytest.raises(ValueError, match=r"body: expected at least one ball"):
        m.integrate([ok], np.array([[0.0, 0.0, np.nan, 0.01]]), 0.0)
    m.integrate([ok], body, 0.0)
    with pytest.raises(ValueError, match=r"frames: expected 1 \(one frame per camera of the first call\), got 2"):
        m.integrate([ok, ok], body, 0.1)
    m.integrate([{**ok, "depth": np.ones((H // 2, W)), "cy": 10.0}], body, 0.1)  # a camera's size may change
    with pytest.raises(ValueError, match=r"map\.voxel: expected a positive value"):
        cn.VoxelMap({"voxel": 0.0})
    with pytest.raises(ValueError, match=r"map\.voxl: unknown field"):
        cn.VoxelMap({"voxl": 0.002})
