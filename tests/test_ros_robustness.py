"""The navigator node survives any input (ROS 2, extra [ros]): a fuzz test over message fields
in-process (the node's own callbacks, no DDS traffic), the issue's killers one by one, an
internal error, the watchdog, the services and run-time parameters; over DDS on this machine:
zero rates on SIGINT/SIGTERM, services by name, and no UDP port bound outside 127.0.0.0/8.

DDS stays on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a domain of its own per test.
"""

from __future__ import annotations

import ipaddress
import os
import random
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import continuum_nav as cn
import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("std_srvs")

_DOMAINS = random.Random(os.getpid() + 1).sample(range(200, 230), 20)
SCENARIO = "paper-fig11-10"


@pytest.fixture
def ros_env(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", str(_DOMAINS.pop()))
    monkeypatch.setenv("ROS_LOG_DIR", str(Path(os.environ.get("TMPDIR", "/tmp")) / "continuum-nav-ros-test-logs"))
    return dict(os.environ)


class _Pub:
    """Stands in for a publisher: keeps what is published."""

    def __init__(self) -> None:
        self.sent: list[Any] = []

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)

    def wait_for_all_acked(self, timeout: Any = None) -> bool:
        return True


@pytest.fixture
def nav(ros_env: dict[str, str]) -> Any:
    """A NavigatorNode on an in-process node (its own context), publishers replaced by _Pub."""
    import rclpy
    from continuum_nav.ros.navigator_node import NavigatorNode

    ctx = rclpy.Context()
    ctx.init(domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("continuum_nav_fuzz", context=ctx, allow_undeclared_parameters=True)
    n = NavigatorNode(node, cn.scenarios.get(SCENARIO), publish_every=1, watchdog_timeout=0.0)
    for name in ("pub_rates", "pub_array", "pub_backbone", "pub_shape", "pub_status"):
        setattr(n, name, _Pub())
    yield n
    node.destroy_node()
    ctx.try_shutdown()


def _stamp(k: int) -> Any:
    from continuum_nav.ros.messages import stamp_from_seconds

    return stamp_from_seconds(100.0 + 0.01 * k)


def _drive(nav: Any, ticks: int, goal: Any = (0.05, -0.03, 0.26), sphere: Any = ((-0.03, 0.06, 0.12, 0.025),)) -> np.ndarray:
    """``ticks`` good ticks on the node's own plant; returns q."""
    from continuum_nav.ros.messages import point_stamped, pose_array, sphere_markers

    robot = nav.robot
    q = getattr(nav, "_test_q", np.zeros(3 * nav.n))
    for _ in range(ticks):
        k = nav.ticks
        nav.callbacks["goal"](point_stamped(goal, _stamp(k)))
        nav.callbacks["obstacles/spheres"](sphere_markers(np.asarray(sphere), _stamp(k)))
        nav.callbacks["tip_sensors"](pose_array(robot.tips(q), _stamp(k)))
        u = np.asarray(nav.pub_rates.sent[-1].velocity)
        q = np.clip(q + nav.dt * u, robot.tendon_limits[:, 0], robot.tendon_limits[:, 1])
    nav._test_q = q
    return q


def _last_rates(nav: Any) -> np.ndarray:
    u = np.asarray(nav.pub_rates.sent[-1].velocity)
    assert u.shape == (3 * nav.n,) and np.isfinite(u).all() and (np.abs(u) <= nav.rate_limits + 1e-12).all()
    assert np.array_equal(np.asarray(nav.pub_array.sent[-1].data), u)
    return u


# ---------------------------------------------------------------------- the issue's killers


def _issue_messages() -> list[tuple[str, Any]]:
    from continuum_nav.ros.messages import (
        cloud_from_points,
        point_stamped,
        sphere_markers,
    )

    s = _stamp(0)
    past = cloud_from_points(np.zeros((2, 3)), s)
    past.fields[2].offset = 12  # z past point_step (12)
    return [
        ("goal", point_stamped([2e6, 0.0, 0.25], s)),
        ("goal", point_stamped([np.nan, 0.0, 0.25], s)),
        ("goal", point_stamped([0.0, -np.inf, 0.25], s)),
        ("obstacles/spheres", sphere_markers(np.array([[1.5e6, 0.0, 0.1, 0.02]]), s)),
        ("obstacles/spheres", sphere_markers(np.array([[0.0, 0.0, 0.1, 3e6]]), s)),
        ("obstacles/points", cloud_from_points(np.array([[3e38, 0.0, 0.1]]), s)),
        ("obstacles/points", past),
    ]


def test_issue_inputs_are_dropped_and_the_last_good_world_stays(nav: Any) -> None:
    _drive(nav, 150)
    assert np.abs(_last_rates(nav)).max() > 1e-3  # moving
    goal, obstacles = np.asarray(nav.nav.goal).copy(), nav._obstacles
    for i, (topic, msg) in enumerate(_issue_messages()):
        nav.callbacks[topic](msg)
        assert nav.malformed == i + 1, topic
        assert nav.faults == 0 and not nav.holds, (topic, nav.holds)
        np.testing.assert_array_equal(nav.nav.goal, goal)
        assert nav._obstacles is obstacles
    # still navigating on the last good world
    from continuum_nav.ros.messages import pose_array

    nav.callbacks["tip_sensors"](pose_array(nav.robot.tips(nav._test_q), _stamp(nav.ticks)))
    assert np.abs(_last_rates(nav)).max() > 1e-3


# ------------------------------------------------------------------------------- depth camera

_CAM_W, _CAM_H, _CAM_F = 160, 120, 150.0


def _camera_view(origin: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The optical frame (columns x right, y down, z forward) looking from ``origin`` at
    ``target`` with world z up, and its quaternion [w, x, y, z]."""
    from continuum_nav.ros.messages import _quaternions

    f = (target - origin) / np.linalg.norm(target - origin)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    m = np.column_stack([r, np.cross(f, r), f])
    x, y, z, w = _quaternions(m[None])[0]
    return m, np.array([w, x, y, z])


def _render(origin: np.ndarray, m: np.ndarray, sphere: np.ndarray) -> np.ndarray:
    """(H, W) z-depths [m] of one sphere (x, y, z, r) through a pinhole at ``origin`` with axes
    ``m`` (ray-sphere intersection; +inf where the ray misses)."""
    u, v = np.meshgrid(np.arange(_CAM_W, dtype=float), np.arange(_CAM_H, dtype=float))
    cam = np.stack([(u - (_CAM_W / 2 - 0.5)) / _CAM_F, (v - (_CAM_H / 2 - 0.5)) / _CAM_F, np.ones_like(u)], axis=-1)
    rays = cam @ m.T
    rays /= np.linalg.norm(rays, axis=-1, keepdims=True)
    o = origin - sphere[:3]
    b = rays @ o
    disc = b * b - (o @ o - sphere[3] ** 2)
    t = -b - np.sqrt(np.where(disc > 0, disc, np.nan))
    return np.where(np.isfinite(t), t * (rays @ m[:, 2]), np.inf)


@pytest.mark.parametrize("camera", [True, False])
def test_a_sphere_seen_only_by_the_depth_camera_is_avoided(nav: Any, camera: bool) -> None:
    """The node's own plant driven to a goal past a sphere that no obstacle topic reports: with
    depth images on camera/depth (its camera_info and pose beside them) the body keeps clear and
    the goal is reached; without them (the control) the same run collides."""
    from continuum_nav.ros.camera import camera_info, depth_image, pose_stamped
    from continuum_nav.ros.messages import point_stamped, pose_array

    sphere = np.array([0.06, 0.02, 0.25, 0.015])
    goal = np.array([0.12, 0.03, 0.2])
    origin = sphere[:3] + np.array([0.3, 0.0, 0.05])
    m, quat = _camera_view(origin, sphere[:3])
    depth = _render(origin, m, sphere)
    robot, q, worst = nav.robot, np.zeros(3 * nav.n), np.inf
    for k in range(600):
        s = _stamp(k)
        nav.callbacks["goal"](point_stamped(goal, s))
        if camera:
            nav.callbacks["camera/camera_info"](camera_info(_CAM_F, _CAM_F, _CAM_W / 2 - 0.5, _CAM_H / 2 - 0.5, _CAM_W, _CAM_H, s))
            nav.callbacks["camera/pose"](pose_stamped(origin, quat, s))
            nav.callbacks["camera/depth"](depth_image(depth, s))
        nav.callbacks["tip_sensors"](pose_array(robot.tips(q), s))
        q = np.clip(q + nav.dt * _last_rates(nav), robot.tendon_limits[:, 0], robot.tendon_limits[:, 1])
        worst = min(worst, float(cn._core.clearance(robot, q, sphere[None])))
    assert nav.malformed == 0 and nav.faults == 0
    if camera:
        assert nav.camera.frames == 600 and nav._camera_cloud is not None and nav._camera_cloud.motion is not None
        assert worst > 0.0, worst
        assert np.linalg.norm(robot.tips(q)[-1] - goal) < 0.005
    else:
        assert worst < 0.0, worst  # without the camera the sphere is not seen, and the body runs into it


def test_camera_messages_that_cannot_be_used_are_dropped(nav: Any) -> None:
    from continuum_nav.ros.camera import camera_info, depth_image, pose_stamped

    s = _stamp(0)
    nav.callbacks["camera/depth"](depth_image(np.ones((4, 4)), s))  # no camera_info or pose yet
    info = camera_info(100.0, 100.0, 1.5, 1.5, 4, 4, s)
    info.d = [0.1, 0.0, 0.0, 0.0, 0.0]
    nav.callbacks["camera/camera_info"](info)  # distorted: the map takes rectified images only
    nav.callbacks["camera/pose"](pose_stamped([0.0, 0.0, np.nan], [1.0, 0.0, 0.0, 0.0], s))
    nav.callbacks["camera/pose"](pose_stamped([0.0, 0.0, 0.5], [1.0, 0.0, 0.0, 0.0], s, frame="map"))
    assert nav.malformed == 4 and nav.faults == 0 and nav.camera.cameras[0].pose is None and nav.camera.cameras[0].intrinsics is None
    nav.callbacks["camera/camera_info"](camera_info(100.0, 100.0, 1.5, 1.5, 4, 4, s))
    nav.callbacks["camera/pose"](pose_stamped([0.0, 0.0, 0.5], [1.0, 0.0, 0.0, 0.0], s))
    bad = depth_image(np.ones((4, 4)), s)
    bad.encoding = "rgb8"
    nav.callbacks["camera/depth"](bad)
    nav.callbacks["camera/depth"](depth_image(np.ones((3, 4)), s))  # not the camera_info's size
    short = depth_image(np.ones((4, 4)), s)
    short.data = short.data[:10]
    nav.callbacks["camera/depth"](short)
    nav.callbacks["camera/depth"](depth_image(-np.ones((4, 4)), s))  # negative depths: the core's check
    assert nav.malformed == 8 and nav.faults == 0 and nav.camera.frames == 0
    nav.callbacks["camera/depth"](depth_image(np.ones((4, 4)), s))
    assert nav.malformed == 8 and nav.camera.frames == 1


# ------------------------------------------------------------------------------------ fuzzing

_FLOATS = [0.0, -0.0, 1e-3, 0.02, 0.1, -0.25, 1e6, -1e6, 1.0000001e6, 2e6, 3e38, -3.4e38, 1e300, 5e-324,
           np.nan, np.inf, -np.inf]
_INTS = [0, 1, 2, 3, 4, 7, 8, 11, 12, 13, 16, 24, 255, 65535, 2**31 - 1, 2**32 - 1]


def _fuzz_message(rng: random.Random, k: int) -> tuple[str, Any]:
    """A message for one of the seven inputs, each field drawn from extremes or sane values."""
    from continuum_nav.ros.messages import point_stamped, pose_array
    from geometry_msgs.msg import Pose
    from sensor_msgs.msg import PointCloud2, PointField
    from visualization_msgs.msg import Marker, MarkerArray

    def f() -> float:
        return rng.choice(_FLOATS) if rng.random() < 0.4 else rng.uniform(-0.3, 0.3)

    stamp = _stamp(k) if rng.random() < 0.8 else _stamp(rng.randrange(0, 10**6))
    frame = "world" if rng.random() < 0.9 else rng.choice(["", "/world", "map", "w\u00f6rld"])
    topic = rng.choice(["goal", "obstacles/spheres", "obstacles/points", "tip_sensors", "camera/depth", "camera/camera_info", "camera/pose"])
    if topic.startswith("camera/"):
        return topic, _fuzz_camera(rng, topic, stamp, frame, f)
    if topic == "goal":
        msg = point_stamped([f(), f(), f()], stamp, frame)
    elif topic == "tip_sensors":
        n = rng.choice([3, 3, 3, 0, 2, 4])
        msg = pose_array(np.array([[f(), f(), f()] for _ in range(n)]).reshape(n, 3), stamp, frame)
        if n and rng.random() < 0.2:
            msg.poses[0] = Pose()
    elif topic == "obstacles/spheres":
        out = MarkerArray()
        ms = []
        for _ in range(rng.randrange(0, 5)):
            m = Marker()
            m.header.frame_id, m.header.stamp = frame, stamp
            m.ns = rng.choice(["a", "b", ""])
            m.id = rng.choice([0, 1, 2, -1, 2**31 - 1])
            m.type = rng.choice([Marker.SPHERE] * 4 + [Marker.CUBE])
            m.action = rng.choice([Marker.ADD] * 4 + [Marker.DELETE, Marker.DELETEALL])
            m.pose.position.x, m.pose.position.y, m.pose.position.z = f(), f(), f()
            m.scale.x = rng.choice([0.05, 0.02, f()])
            ms.append(m)
        out.markers = ms
        msg = out
    else:
        msg = PointCloud2()
        msg.header.frame_id, msg.header.stamp = frame, stamp
        msg.height = rng.choice([0, 1, 1, 2, 2**32 - 1])
        msg.width = rng.choice([0, 1, 3, 5, 2**32 - 1])
        names = rng.choice([["x", "y", "z"], ["x", "y"], ["z", "x", "y", "i"], ["x", "x", "y", "z"]])
        msg.fields = [PointField(name=nm, offset=rng.choice(_INTS[:12]) if rng.random() < 0.3 else 4 * i,
                                 datatype=rng.choice([PointField.FLOAT32] * 5 + [PointField.FLOAT64, PointField.UINT8, 0, 9]),
                                 count=rng.choice([1, 1, 1, 0, 3])) for i, nm in enumerate(names)]
        msg.point_step = rng.choice([12, 12, 16, 0, 4, 11, 2**32 - 1])
        msg.row_step = rng.choice([0, msg.point_step * msg.width % 2**32, 7, 2**32 - 1])
        msg.is_bigendian = rng.random() < 0.2
        pts = np.array([f() for _ in range(rng.randrange(0, 60))], dtype=np.float64)
        data = pts.astype(np.float32).tobytes() if rng.random() < 0.7 else bytes(rng.randrange(256) for _ in range(rng.randrange(0, 40)))
        msg.data = data
    return topic, msg


def _fuzz_camera(rng: random.Random, topic: str, stamp: Any, frame: str, f: Any) -> Any:
    from continuum_nav.ros.camera import camera_info, depth_image, pose_stamped

    if topic == "camera/pose":
        return pose_stamped([f(), f(), f()], [f(), f(), f(), f()] if rng.random() < 0.3 else [1.0, 0.0, 0.0, 0.0], stamp, frame)
    w, h = rng.choice([(8, 6), (8, 6), (8, 6), (0, 6), (1, 1), (7, 6)])
    if topic == "camera/camera_info":
        msg = camera_info(rng.choice([10.0, f()]), rng.choice([10.0, f()]), rng.choice([3.5, f()]), rng.choice([2.5, f()]), w, h, stamp)
        if rng.random() < 0.2:
            msg.d = [f() for _ in range(5)]
        return msg
    msg = depth_image(np.array([[rng.choice([0.3, f()]) for _ in range(8)] for _ in range(6)]), stamp)
    if rng.random() < 0.3:
        msg.height, msg.width = rng.choice([0, 1, 6, 2**32 - 1]), rng.choice([0, 1, 8, 2**32 - 1])
    if rng.random() < 0.2:
        msg.encoding = rng.choice(["16UC1", "rgb8", "", "32FC3"])
    if rng.random() < 0.2:
        msg.step = rng.choice([0, 1, 31, 32, 2**32 - 1])
    if rng.random() < 0.1:
        msg.data = bytes(rng.randrange(256) for _ in range(rng.randrange(0, 200)))
    msg.is_bigendian = rng.random() < 0.1
    return msg


@pytest.mark.parametrize("seed", range(4))
def test_fuzzed_messages_never_fault_the_node(nav: Any, seed: int) -> None:
    """2000 fuzzed messages per seed, with good ticks between: every bad message is a counted
    drop (never an internal error), every answer is finite and within the rate limits."""
    import warnings

    rng = random.Random(seed)
    _drive(nav, 120)
    answers = len(nav.pub_rates.sent)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy overflow warnings would mean unchecked arithmetic
        for k in range(2000):
            with np.errstate(over="ignore", invalid="ignore"):  # the fuzzer's own float32 casts
                topic, msg = _fuzz_message(rng, nav.ticks + k)
            nav.callbacks[topic](msg)
            if topic == "tip_sensors":
                answers += 1
                assert len(nav.pub_rates.sent) == answers
                _last_rates(nav)
            assert nav.faults == 0, f"message {k} on {topic} raised an internal error"
            if k % 50 == 49:
                _drive(nav, 1)
                answers += 1
                _last_rates(nav)
    assert nav.malformed > 100  # the fuzzer did produce bad messages
    assert np.isfinite(np.asarray(nav.ekf.state)).all()
    # and the node still navigates after it all
    nav.ekf.reset_health()
    _drive(nav, 30)
    _last_rates(nav)


def test_an_internal_error_answers_zero_and_holds_until_good_input(nav: Any) -> None:
    _drive(nav, 150)
    assert np.abs(_last_rates(nav)).max() > 1e-3

    class Boom:
        def update(self, *a: Any, **k: Any) -> Any:
            raise RuntimeError("tracker bug")

    tracker, nav.tracker = nav.tracker, Boom()
    sent = len(nav.pub_rates.sent)
    _drive(nav, 1)  # the sphere callback fails: a zero command at once, then the tick holds
    assert nav.faults == 1 and "obstacles/spheres" in nav.holds
    assert all((np.asarray(m.velocity) == 0).all() for m in nav.pub_rates.sent[sent:])
    nav.tracker = tracker
    _drive(nav, 2)
    assert not nav.holds and np.abs(_last_rates(nav)).max() > 1e-3

    def broken(*a: Any, **k: Any) -> Any:
        raise ZeroDivisionError("command bug")

    sup = nav.supervisor

    class Sup:
        command = staticmethod(broken)

    nav.supervisor = Sup()
    _drive(nav, 1)
    assert nav.faults == 2 and (np.asarray(nav.pub_rates.sent[-1].velocity) == 0).all()
    nav.supervisor = sup
    _drive(nav, 1)
    assert np.abs(_last_rates(nav)).max() > 1e-3


def test_watchdog_sends_zero_rates_when_tips_go_stale(nav: Any) -> None:
    _drive(nav, 150)
    nav.watchdog_timeout = 0.05
    sent = len(nav.pub_rates.sent)
    nav._on_watchdog()
    assert len(nav.pub_rates.sent) == sent  # fresh readings: nothing
    nav._last_tip = time.monotonic() - 0.1
    nav._on_watchdog()
    assert nav.stale and len(nav.pub_rates.sent) == sent + 1
    assert (np.asarray(nav.pub_rates.sent[-1].velocity) == 0).all() and (nav.u_prev == 0).all()
    assert nav.status_values()["tips_stale"] is True
    _drive(nav, 1)
    assert not nav.stale


def test_services_and_run_time_parameters(nav: Any) -> None:
    from rclpy.parameter import Parameter
    from std_srvs.srv import SetBool, Trigger

    _drive(nav, 150)
    srv = nav.services
    res = srv._pause(SetBool.Request(data=True), SetBool.Response())
    assert res.success and nav.paused
    _drive(nav, 2)
    assert (np.asarray(nav.pub_rates.sent[-1].velocity) == 0).all() and nav.mode == "paused"
    srv._pause(SetBool.Request(data=False), SetBool.Response())
    _drive(nav, 2)
    assert np.abs(_last_rates(nav)).max() > 1e-3
    # health flags: raised by a biased tip (the plant moved, the readings did not), then cleared
    nav.ekf.reset_health()
    assert srv._reset_health(Trigger.Request(), Trigger.Response()).success
    res = srv._reset_estimator(Trigger.Request(), Trigger.Response())
    assert res.success and not nav.ekf.ready
    _drive(nav, 2)
    assert (np.asarray(nav.pub_rates.sent[-1].velocity) == 0).all()  # estimating again
    _drive(nav, 100)
    assert nav.ekf.ready
    # parameters, through the node's own set_parameters (the service's path)
    node = nav.node
    ok = node.set_parameters([Parameter("goal", value=[0.02, 0.01, 0.27])])[0]
    assert ok.successful and np.allclose(nav.nav.goal, [0.02, 0.01, 0.27])
    for p, reason in ((Parameter("goal", value=[2e6, 0.0, 0.2]), "goal: expected coordinates within +-1e6"),
                      (Parameter("navigator.gain", value=-1.0), "navigator.gain: expected a non-negative finite number"),
                      (Parameter("sensor.noise", value=0.01), "parameter sensor.noise: read at start"),
                      (Parameter("publish_every", value=-2), "parameter publish_every: expected a tick count")):
        r = node.set_parameters([p])[0]
        assert not r.successful and reason in r.reason, (p.name, r.reason)
    np.testing.assert_allclose(nav.nav.goal, [0.02, 0.01, 0.27])  # the rejected ones changed nothing
    assert nav.nav.gains["gain"] == cn.scenarios.get(SCENARIO).to_dict()["navigator"]["gain"]
    r = node.set_parameters([Parameter("navigator.gain", value=2.5)])[0]
    assert r.successful and nav.nav.gains["gain"] == 2.5
    np.testing.assert_allclose(nav.nav.goal, [0.02, 0.01, 0.27])  # the new navigator keeps the goal
    # status and shape views
    _drive(nav, 1)
    shape = nav.pub_shape.sent[-1]
    assert len(shape.poses) == nav.n
    tips = nav.robot.tips(nav.q_last)
    got = np.array([[p.position.x, p.position.y, p.position.z] for p in shape.poses])
    np.testing.assert_allclose(got, tips, atol=1e-12)
    quat = np.array([[p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w] for p in shape.poses])
    np.testing.assert_allclose(np.linalg.norm(quat, axis=1), 1.0, atol=1e-12)


def test_quaternions_match_the_rotations() -> None:
    from continuum_nav.ros.messages import _quaternions

    rng = np.random.default_rng(0)
    q = rng.normal(size=(200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q.T
    rot = np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                    np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                    np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], 1)
    got = _quaternions(rot)
    sign = np.sign((got * q).sum(axis=1, keepdims=True))
    np.testing.assert_allclose(got * sign, q, atol=1e-12)


def test_rate_limited_log() -> None:
    from continuum_nav.ros.ratelog import RateLimitedLog

    lines: list[str] = []

    class L:
        def warning(self, s: str) -> None:
            lines.append(s)

    now = [0.0]
    log = RateLimitedLog(L(), period=10.0, clock=lambda: now[0])
    assert log.report("a", "first") and not log.report("a", "again") and log.report("b", "other")
    now[0] = 10.5
    assert log.report("a", "later")
    assert len(lines) == 3 and "(1 more since the last such line)" in lines[2]


# --------------------------------------------------------------------------------- over DDS


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "continuum_nav.cli", "ros", *args]


def _client(domain: int) -> Any:
    import rclpy
    from geometry_msgs.msg import PoseArray
    from rclpy.executors import SingleThreadedExecutor
    from sensor_msgs.msg import JointState

    ctx = rclpy.Context()
    ctx.init(domain_id=domain)
    node = rclpy.create_node("test_robust_client", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    answers: list[Any] = []
    pub = node.create_publisher(PoseArray, "tip_sensors", 10)
    sub = node.create_subscription(JointState, "tendon_rates", answers.append, 10)
    return ctx, node, ex, pub, sub, answers


def _spin_until(ex: Any, cond: Any, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if cond():
            return True
        ex.spin_once(timeout_sec=0.05)
    return cond()


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_zero_rates_on_exit_and_issue_inputs_over_dds(ros_env: dict[str, str], sig: int) -> None:
    from continuum_nav.ros.messages import pose_array

    proc = subprocess.Popen(_cmd("navigator", SCENARIO), env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctx, node, ex, pub, sub, answers = _client(int(ros_env["ROS_DOMAIN_ID"]))
    try:
        from geometry_msgs.msg import PointStamped
        from sensor_msgs.msg import PointCloud2
        from visualization_msgs.msg import MarkerArray

        pubs = {"goal": node.create_publisher(PointStamped, "goal", 10),
                "obstacles/spheres": node.create_publisher(MarkerArray, "obstacles/spheres", 10),
                "obstacles/points": node.create_publisher(PointCloud2, "obstacles/points", 10)}
        assert _spin_until(ex, lambda: pub.get_subscription_count() and sub.get_publisher_count()
                           and all(p.get_subscription_count() for p in pubs.values()), 30), "navigator not up"
        ex.spin_once(timeout_sec=0.3)
        robot = cn.scenarios.get(SCENARIO).robot()
        q = np.zeros(9)
        for k in range(300):  # the default goal: ready, then moving
            n0 = len(answers)
            pub.publish(pose_array(robot.tips(q), _stamp(k)))
            assert _spin_until(ex, lambda n0=n0: len(answers) > n0, 5), f"no answer at tick {k}"
            q = q + 0.01 * np.asarray(answers[-1].velocity)
            if k == 200:
                for topic, msg in _issue_messages():
                    pubs[topic].publish(msg)
                ex.spin_once(timeout_sec=0.1)
            if k == 270:  # a new goal after the bad ones: the node still takes good input
                from continuum_nav.ros.messages import point_stamped

                pubs["goal"].publish(point_stamped([-0.04, 0.02, 0.27], _stamp(k)))
                ex.spin_once(timeout_sec=0.05)
        assert proc.poll() is None, proc.communicate()[1]
        assert np.abs(answers[-1].velocity).max() > 1e-4, "not moving before the signal"
        n0 = len(answers)
        proc.send_signal(sig)
        assert _spin_until(ex, lambda: len(answers) > n0, 10), "no zero command on exit"
        assert (np.asarray(answers[-1].velocity) == 0).all()
        _, err = proc.communicate(timeout=30)
        assert proc.returncode == 0, err
        assert "Traceback" not in err
        for text in ("goal: expected coordinates within +-1e6", "non-finite position", "spheres: expected coordinates",
                     "points: expected coordinates within +-1e6", "field z at offset 12"):
            assert text in err, (text, err)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def _udp_binds(pid: int) -> list[str]:
    out = subprocess.run(["ss", "-H", "-lunp"], capture_output=True, text=True, timeout=30).stdout
    addrs = []
    for line in out.splitlines():
        if f"pid={pid}," in line:
            local = line.split()[3]
            addrs.append(local.rsplit(":", 1)[0].strip("[]"))
    return addrs


@pytest.mark.skipif(shutil.which("ss") is None, reason="ss (iproute2) is not installed")
@pytest.mark.parametrize("network", [False, True])
def test_dds_binds_loopback_only_unless_network(ros_env: dict[str, str], network: bool) -> None:
    args = ["navigator", SCENARIO] + (["--network"] if network else [])
    proc = subprocess.Popen(_cmd(*args), env=ros_env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    ctx, node, ex, pub, sub, _answers = _client(int(ros_env["ROS_DOMAIN_ID"]))
    try:
        assert _spin_until(ex, lambda: pub.get_subscription_count() and sub.get_publisher_count(), 30), "navigator not up"
        addrs = _udp_binds(proc.pid)
        assert addrs, "the node binds no UDP socket at all"
        outside = [a for a in addrs if not ipaddress.ip_address(a).is_loopback]
        if network:  # the control: Fast DDS's defaults do bind elsewhere, so the check can fail
            assert outside, addrs
        else:
            assert not outside, addrs
    finally:
        proc.send_signal(signal.SIGINT)
        proc.communicate(timeout=30)
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()


def test_sim_node_ignores_garbled_status_and_answers(ros_env: dict[str, str]) -> None:
    import rclpy
    from continuum_nav.ros.sim_node import SimNode
    from continuum_nav.ros.world import World
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import JointState

    ctx = rclpy.Context()
    ctx.init(domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("continuum_nav_sim_fuzz", context=ctx)
    try:
        sim = SimNode(node, World(cn.scenarios.get(SCENARIO)))
        for value in ("2.5", "x", "", "-1", "99", "1e3", "\u0663"):
            st = DiagnosticStatus(name="continuum_nav: navigator", values=[KeyValue(key="active_segments", value=value),
                                                                          KeyValue(key="ready", value="maybe")])
            sim._on_status(DiagnosticArray(status=[st]))
            assert sim.active_segments == 0 and sim.ready is False
        st = DiagnosticStatus(name="continuum_nav: navigator", values=[KeyValue(key="active_segments", value="2"),
                                                                      KeyValue(key="ready", value="true")])
        sim._on_status(DiagnosticArray(status=[st]))
        assert sim.active_segments == 2 and sim.ready is True
        sim._pending = 5
        bad = JointState()
        bad.header.stamp.nanosec = 5
        bad.velocity = [float("nan")] * 9
        sim._on_rates(bad)
        assert sim._reply is None and sim.bad_replies == 1
    finally:
        node.destroy_node()
        ctx.try_shutdown()
