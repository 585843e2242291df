"""Several depth cameras on the navigator node (ROS 2, extra [ros]), in-process through the node's
own callbacks as tests/test_ros_robustness.py drives it: one map for all cameras, each in its
slot; a set integrates once every camera has a new image, or after the sync timeout with an empty
frame in the slots without one; the empty frame changes no cell; the parameters' errors.
"""

from __future__ import annotations

import os
import random
from pathlib import Path
from typing import Any

import continuum_nav as cn
import numpy as np
import pytest

pytest.importorskip("rclpy")

from test_ros_robustness import (  # noqa: E402
    _CAM_F, _CAM_H, _CAM_W, _drive, _fuzz_message, _last_rates, _Pub, _camera_view, _render, _stamp,
)

_DOMAINS = random.Random(os.getpid() + 2).sample(range(200, 230), 20)
SCENARIO = "paper-fig11-10"
#: The sphere only the `side` camera sees, the goal past it and the camera's optical centre (those
#: of test_a_sphere_seen_only_by_the_depth_camera_is_avoided).
SPHERE = np.array([0.06, 0.02, 0.25, 0.015])
GOAL = np.array([0.12, 0.03, 0.2])
SIDE = SPHERE[:3] + np.array([0.3, 0.0, 0.05])
#: `front` looks at the lower workspace from -y: the sphere (z >= 0.235) lies above its view
#: (z <= 0.19 at the axis' depth), so it sees nothing within range and frees what it sees.
FRONT, FRONT_AT = np.array([0.0, -0.35, 0.05]), np.array([0.0, 0.0, 0.05])


@pytest.fixture
def make_nav(monkeypatch: pytest.MonkeyPatch) -> Any:
    """NavigatorNode(**kwargs) on in-process nodes (own context each), publishers kept, the
    camera clock a counter the test advances (``nav.clock_now[0]``)."""
    import rclpy
    from continuum_nav.ros.navigator_node import NavigatorNode

    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_LOG_DIR", str(Path(os.environ.get("TMPDIR", "/tmp")) / "continuum-nav-ros-test-logs"))
    made: list[tuple[Any, Any]] = []

    def make(**kwargs: Any) -> Any:
        ctx = rclpy.Context()
        ctx.init(domain_id=_DOMAINS.pop())
        node = rclpy.create_node("continuum_nav_cameras", context=ctx, allow_undeclared_parameters=True)
        made.append((node, ctx))
        n = NavigatorNode(node, cn.scenarios.get(SCENARIO), publish_every=1, watchdog_timeout=0.0, **kwargs)
        for name in ("pub_rates", "pub_array", "pub_backbone", "pub_shape", "pub_status"):
            setattr(n, name, _Pub())
        n.clock_now = [0.0]
        n.camera.clock = lambda: n.clock_now[0]
        return n

    yield make
    for node, ctx in made:
        node.destroy_node()
        ctx.try_shutdown()


def _feed_camera(nav: Any, name: str, origin: np.ndarray, target: np.ndarray, depth: np.ndarray | None, s: Any) -> None:
    """camera_info and pose of camera ``name`` (looking from ``origin`` at ``target``), and its
    depth image unless ``depth`` is None."""
    from continuum_nav.ros.camera import camera_info, depth_image, pose_stamped

    _m, quat = _camera_view(origin, target)
    nav.callbacks[f"{name}/camera_info"](camera_info(_CAM_F, _CAM_F, _CAM_W / 2 - 0.5, _CAM_H / 2 - 0.5, _CAM_W, _CAM_H, s))
    nav.callbacks[f"{name}/pose"](pose_stamped(origin, quat, s))
    if depth is not None:
        nav.callbacks[f"{name}/depth"](depth_image(depth, s))


def _tick(nav: Any, q: np.ndarray, s: Any) -> np.ndarray:
    from continuum_nav.ros.messages import pose_array

    nav.callbacks["tip_sensors"](pose_array(nav.robot.tips(q), s))
    robot = nav.robot
    return np.clip(q + nav.dt * _last_rates(nav), robot.tendon_limits[:, 0], robot.tendon_limits[:, 1])


def _views() -> tuple[np.ndarray, np.ndarray]:
    """(front's image: nothing in range, side's image of the sphere)."""
    m_front, _ = _camera_view(FRONT, FRONT_AT)
    front = _render(FRONT, m_front, SPHERE)
    assert np.isinf(front).all()  # the sphere is out of front's view
    m_side, _ = _camera_view(SIDE, SPHERE[:3])
    side = _render(SIDE, m_side, SPHERE)
    assert np.isfinite(side).sum() > 100
    return front, side


@pytest.mark.parametrize("side_images", [True, False])
def test_a_sphere_seen_only_by_the_second_camera_is_avoided(make_nav: Any, side_images: bool) -> None:
    """Two cameras, the sphere in the second one's view only: with its images the body keeps
    clear and reaches the goal; with them withheld (its camera_info and pose still sent) the
    map has the first camera's frames only and the same run collides."""
    from continuum_nav.ros.messages import point_stamped

    nav = make_nav(cameras=["front", "/rig/side"], camera_sync_timeout=0.095)
    topics = sorted(sub.topic_name for sub in nav.subscriptions)
    assert [t for t in topics if "front" in t or "side" in t] == [
        "/front/camera_info", "/front/depth", "/front/pose", "/rig/side/camera_info", "/rig/side/depth", "/rig/side/pose"]
    assert not any(t.startswith("/camera/") for t in topics)
    front, side = _views()
    q, worst = np.zeros(3 * nav.n), np.inf
    for k in range(600):
        s = _stamp(k)
        nav.clock_now[0] = 0.01 * k
        nav.callbacks["goal"](point_stamped(GOAL, s))
        _feed_camera(nav, "front", FRONT, FRONT_AT, front, s)
        _feed_camera(nav, "/rig/side", SIDE, SPHERE[:3], side if side_images else None, s)
        q = _tick(nav, q, s)
        worst = min(worst, float(cn._core.clearance(nav.robot, q, SPHERE[None])))
    assert nav.malformed == 0 and nav.faults == 0
    cams = nav.camera.cameras
    if side_images:
        assert nav.camera.frames == 600 and cams[0].fused == 600 and cams[1].fused == 600
        assert worst > 0.0, worst
        assert np.linalg.norm(nav.robot.tips(q)[-1] - GOAL) < 0.005
    else:
        # the first set waited the timeout (10 ticks of 0.01 s on the test's clock) for side, then front alone each tick
        assert nav.camera.frames == 590 and cams[0].fused == 590 and cams[1].fused == 0 and cams[1].silent
        assert worst < 0.0, worst


def test_a_silent_camera_does_not_stop_the_map(make_nav: Any) -> None:
    """Both cameras fuse together; when one goes silent the other's images are held until the
    sync timeout, then fused (never one twice), each at once while the silent one stays silent;
    when it speaks again the sets wait for it again. A set whose wait is over is fused on a tip
    tick too, when no image comes to close it."""
    nav = make_nav(cameras=["front", "side"], camera_sync_timeout=0.095)
    front, side = _views()
    cams, q = nav.camera.cameras, np.zeros(3 * nav.n)

    def step(k: int, front_image: bool = True, side_image: bool = True) -> None:
        nonlocal q
        s = _stamp(k)
        nav.clock_now[0] = 0.01 * k
        _feed_camera(nav, "front", FRONT, FRONT_AT, front if front_image else None, s)
        _feed_camera(nav, "side", SIDE, SPHERE[:3], side if side_image else None, s)
        q = _tick(nav, q, s)

    for k in range(5):
        step(k)
    assert nav.camera.frames == 5 and cams[1].fused == 5
    for k in range(5, 15):  # side silent: front's image held (the newest in place of older ones)
        step(k, side_image=False)
        assert nav.camera.frames == 5
    step(15, side_image=False)  # 0.1 s since the first held image: fused with side's slot empty
    assert nav.camera.frames == 6 and cams[0].fused == 6 and cams[1].fused == 5 and cams[1].silent
    for k in range(16, 26):  # side stays silent: each front image at once
        step(k, side_image=False)
        assert nav.camera.frames == k - 9
    assert nav.camera.frames == 16 and cams[0].fused == 16
    step(26, front_image=False)  # side again: held, waiting for front
    assert nav.camera.frames == 16 and not cams[1].silent
    step(27)  # front's image closes the set (side's of tick 26); side's of tick 27 is held
    assert nav.camera.frames == 17 and cams[0].fused == 17 and cams[1].fused == 6
    for k in range(28, 37):  # then both stop but side at tick 28: its newest image held, no image to close the set
        step(k, front_image=False, side_image=k == 28)
        assert nav.camera.frames == 17
    step(37, front_image=False, side_image=False)  # 0.1 s since tick 27: fused on the tip tick
    assert nav.camera.frames == 18 and cams[1].fused == 7 and cams[0].silent
    assert nav.malformed == 0 and nav.faults == 0
    assert nav._camera_cloud is not None and len(nav._camera_cloud) > 0  # side's sphere is in the map


def test_a_camera_without_camera_info_or_pose_leaves_the_others_alone(make_nav: Any) -> None:
    """A configured camera that never publishes anything: after the first timeout the other
    camera runs as alone (the sphere avoided, the goal reached); and an image the map refuses
    (a principal point outside the image: the core's check) empties only its own slot."""
    from continuum_nav.ros.camera import camera_info, depth_image
    from continuum_nav.ros.messages import point_stamped

    nav = make_nav(cameras=["ghost", "camera"])
    _front, side = _views()
    q, worst = np.zeros(3 * nav.n), np.inf
    for k in range(600):
        s = _stamp(k)
        nav.clock_now[0] = 0.01 * k
        nav.callbacks["goal"](point_stamped(GOAL, s))
        _feed_camera(nav, "camera", SIDE, SPHERE[:3], side, s)
        q = _tick(nav, q, s)
        worst = min(worst, float(cn._core.clearance(nav.robot, q, SPHERE[None])))
    assert nav.malformed == 0 and nav.faults == 0
    ghost, cam = nav.camera.cameras
    assert nav.camera.frames == 590 and cam.fused == 590 and ghost.fused == 0 and ghost.silent
    assert worst > 0.0, worst
    assert np.linalg.norm(nav.robot.tips(q)[-1] - GOAL) < 0.005
    # ghost's camera_info puts its principal point outside its image: the map refuses its frame
    s = _stamp(600)
    nav.callbacks["ghost/camera_info"](camera_info(100.0, 100.0, 500.0, 1.5, 4, 4, s))
    nav.callbacks["ghost/pose"](_pose_at(SIDE, s))
    nav.callbacks["ghost/depth"](depth_image(np.ones((4, 4)), s))
    _feed_camera(nav, "camera", SIDE, SPHERE[:3], side, s)
    assert nav.malformed == 1 and nav.faults == 0
    assert nav.camera.frames == 591 and cam.fused == 591 and ghost.fused == 0


def _pose_at(origin: np.ndarray, s: Any) -> Any:
    from continuum_nav.ros.camera import pose_stamped

    return pose_stamped(origin, [1.0, 0.0, 0.0, 0.0], s)


def test_the_empty_frame_changes_nothing_in_the_map() -> None:
    """The empty frame in a slot (one NaN pixel at the origin looking up the workspace, so the
    sphere's cells lie in its view) against no such slot at all: the same cells and the same
    cloud, point for point and motion for motion, over a run of a moving sphere."""
    from continuum_nav.ros.camera import empty_frame

    robot = cn.scenarios.get(SCENARIO).robot()
    sig = np.asarray(robot.backbone_sigmas(20))
    radii = np.asarray(robot.radii)[np.minimum(np.floor(sig).astype(int), robot.n_segments - 1)]
    body = np.column_stack([robot.position(np.zeros(3 * robot.n_segments), sig), radii])
    m_side, quat = _camera_view(SIDE, SPHERE[:3])
    config = {"range": 0.1}  # the straight body's cloud reaches the sphere
    alone, beside, first = cn.VoxelMap(config), cn.VoxelMap(config), cn.VoxelMap(config)
    empty = empty_frame(2.0)
    c = SPHERE[:3]
    assert abs(c[0] / c[2]) < 0.5 and abs(c[1] / c[2]) < 0.5  # the empty frame's one pixel looks at it
    for k in range(40):
        sphere = SPHERE + np.array([0.0005 * k, 0.0, 0.0, 0.0])  # 5 cm/s
        frame = {"depth": _render(SIDE, m_side, sphere), "position": SIDE, "orientation": quat, "fx": _CAM_F, "fy": _CAM_F,
                 "cx": _CAM_W / 2 - 0.5, "cy": _CAM_H / 2 - 0.5, "max_range": 2.0, "grow": 0.005}
        t = 0.01 * k
        a = alone.integrate([frame], body, t)
        b = beside.integrate([frame, empty], body, t)
        f = first.integrate([empty, frame], body, t)
        assert a == b == f, (k, a, b, f)
        for other in (beside, first):
            assert other.counts == alone.counts
            assert np.array_equal(other.cloud.points, alone.cloud.points)
            got, want = other.cloud.motion, alone.cloud.motion  # (velocities, uncertainties), None for no points
            assert (got is None) == (want is None), k
            assert want is None or all(np.array_equal(g, w) for g, w in zip(got, want, strict=True)), k
    assert alone.counts[0] > 50 and len(alone.cloud) > 50


@pytest.mark.parametrize("seed", range(2))
def test_fuzzed_messages_on_two_cameras_never_fault_the_node(make_nav: Any, seed: int) -> None:
    """test_fuzzed_messages_never_fault_the_node's messages, the camera ones to either of two
    cameras, the clock stepping past the sync timeout now and then: partial sets, refused frames
    and silent cameras are counted drops at worst, never an internal error."""
    import warnings

    from continuum_nav.ros.camera import camera_info, depth_image

    rng = random.Random(seed)
    nav = make_nav(cameras=["camera", "side"])
    _drive(nav, 120)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k in range(2000):
            with np.errstate(over="ignore", invalid="ignore"):
                topic, msg = _fuzz_message(rng, nav.ticks + k)
            if topic.startswith("camera/") and rng.random() < 0.5:
                topic = "side/" + topic.split("/", 1)[1]
            nav.clock_now[0] += rng.choice([0.0, 0.01, 0.2])
            nav.callbacks[topic](msg)
            if topic == "tip_sensors":
                _last_rates(nav)
            assert nav.faults == 0, f"message {k} on {topic} raised an internal error"
            if k % 50 == 49:
                for name in ("camera", "side"):  # a good image now and then, between the fuzzed ones
                    if rng.random() < 0.7:
                        s = _stamp(nav.ticks)
                        nav.callbacks[f"{name}/camera_info"](camera_info(100.0, 100.0, 1.5, 1.5, 4, 4, s))
                        nav.callbacks[f"{name}/pose"](_pose_at(np.array([0.0, 0.0, 0.5]), s))
                        nav.callbacks[f"{name}/depth"](depth_image(np.ones((4, 4)), s))
                _drive(nav, 1)
                _last_rates(nav)
    assert nav.malformed > 100 and nav.camera.frames > 10  # bad messages were made, and sets fused
    assert min(c.fused for c in nav.camera.cameras) > 0
    assert np.isfinite(np.asarray(nav.ekf.state)).all()


@pytest.mark.parametrize("params, expect", [
    ({"cameras": "front"}, "parameter cameras: expected a list of distinct topic namespaces"),
    ({"cameras": []}, "parameter cameras: expected a list"),
    ({"cameras": ["front", "front"]}, "parameter cameras: expected a list of distinct"),
    ({"cameras": ["front", "2nd"]}, "parameter cameras: expected"),
    ({"cameras": ["front/"]}, "parameter cameras: expected"),
    ({"cameras": ["a//b"]}, "parameter cameras: expected"),
    ({"cameras": [3]}, "parameter cameras: expected"),
    ({"camera_sync_timeout": 0.0}, "parameter camera_sync_timeout: expected seconds > 0, got 0.0"),
    ({"camera_sync_timeout": -1}, "parameter camera_sync_timeout: expected seconds > 0"),
    ({"camera_sync_timeout": float("nan")}, "parameter camera_sync_timeout: expected seconds > 0"),
    ({"camera_sync_timeout": True}, "parameter camera_sync_timeout: expected seconds > 0"),
    ({"camera_sync_timeout": "0.1"}, "parameter camera_sync_timeout: expected seconds > 0"),
])
def test_bad_camera_parameters_are_one_line_errors(params: dict[str, Any], expect: str) -> None:
    from continuum_nav.ros.params import OverrideError, split_parameters

    with pytest.raises(OverrideError) as e:
        split_parameters(params)
    assert str(e.value).startswith(expect) and "\n" not in str(e.value), str(e.value)


def test_camera_parameters_are_read_at_start(make_nav: Any) -> None:
    from continuum_nav.ros.params import split_parameters
    from rclpy.parameter import Parameter

    node, _ = split_parameters({"cameras": ("front", "/rig/side"), "camera_sync_timeout": 1})
    assert node["cameras"] == ["front", "/rig/side"] and node["camera_sync_timeout"] == 1.0
    assert split_parameters({})[0]["cameras"] == ["camera"]
    nav = make_nav()
    assert [c.name for c in nav.camera.cameras] == ["camera"] and nav.camera.sync_timeout == 0.1
    for p in (Parameter("cameras", value=["front"]), Parameter("camera_sync_timeout", value=0.5)):
        r = nav.node.set_parameters([p])[0]
        assert not r.successful and r.reason == f"parameter {p.name}: read at start (restart the node to change it)", r.reason
