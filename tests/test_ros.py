"""The ROS 2 nodes (extra [ros]) over real DDS on this machine: the navigator and the simulated
robot as separate processes closing the loop, a test client with its own plant driving the
navigator alone, malformed messages, parameter overrides; plus the DDS-free pieces (message
decoding, obstacle motion, goal sequence, the simulated world) against ``cn.simulate``.

Every test that touches DDS keeps it on this host (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST) in a
domain of its own (ROS_DOMAIN_ID drawn in 100-199, distinct per test).
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from collections.abc import Mapping
from typing import Any

import continuum_nav as cn
import numpy as np
import pytest
from continuum_nav.ros.params import OverrideError, apply_overrides, split_parameters
from continuum_nav.ros.world import GoalSequence, World, obstacle_centers

_DOMAINS = random.Random(os.getpid()).sample(range(100, 200), 40)


def _package_path(env: Mapping[str, str]) -> str:
    """PYTHONPATH for a child process: the directory of the continuum_nav this test imported (the
    installed package in CI, the source tree in development), then the caller's own."""
    return os.pathsep.join([str(Path(cn.__file__).resolve().parents[1]), env.get("PYTHONPATH", "")])


@pytest.fixture
def ros_env(monkeypatch: pytest.MonkeyPatch) -> dict[str, str]:
    """This test's DDS settings (also set in os.environ for in-process nodes)."""
    domain = str(_DOMAINS.pop())
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    monkeypatch.setenv("ROS_DOMAIN_ID", domain)
    monkeypatch.setenv("ROS_LOG_DIR", str(Path(os.environ.get("TMPDIR", "/tmp")) / "continuum-nav-ros-test-logs"))
    return dict(os.environ)


def _cmd(*args: str) -> list[str]:
    return [sys.executable, "-m", "continuum_nav.cli", "ros", *args]


def _start_navigator(env: dict[str, str], *args: str) -> subprocess.Popen:
    return subprocess.Popen(_cmd("navigator", *args), env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _stop(proc: subprocess.Popen) -> str:
    """SIGINT, then the node's stderr (it must exit by itself, status 0)."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
    try:
        # DDS teardown can take seconds on a loaded 2-core CI machine.
        _, err = proc.communicate(timeout=30)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f"the node did not stop on SIGINT: {err}")
    assert proc.returncode == 0, err
    return err


# --------------------------------------------------------------------------------- closed loop


def _closed_loop(env: dict[str, str], name: str, tmp_path: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    nav = _start_navigator(env, name)
    try:
        out = tmp_path / "metrics.json"
        sim = subprocess.run(_cmd("sim", name, "--rate", "0", "--metrics-out", str(out), "--quiet"), env=env,
                             capture_output=True, text=True, timeout=120)
        assert sim.returncode == 0, sim.stderr
    finally:
        _stop(nav)
    return json.loads(out.read_text()), cn.simulate(cn.scenarios.get(name)).metrics


@pytest.mark.parametrize("name", ["paper-fig11-8", "cluttered-points"])
def test_closed_loop_over_dds_matches_simulate(ros_env: dict[str, str], name: str, tmp_path: Path) -> None:
    ros, ref = _closed_loop(ros_env, name, tmp_path)
    sc = cn.scenarios.get(name)
    # Every tick answered, in lockstep, within the run.
    assert ros["ticks"] == sc.n_ticks == ref["ticks"]
    assert ros["missed_commands"] == 0 and ros["answered"] == ros["ticks"]
    assert ros["latency_ms"]["n"] == ros["ticks"]
    assert ros["missed_ticks"] == [] and ros["late_answer_latency_ms"] == [] and ros["stale_replies"] == 0
    # The loop's outcome: every goal reached, no collision, as in the Rust closed loop.
    assert ref["reached"] and ros["reached"]
    assert ros["goals_reached"] == ref["goals_reached"] == ref["position_goals"]
    assert not ref["collided"] and not ros["collided"]
    assert ros["final_tip_error"] < sc.goal_tolerance
    # Metrics close to cn.simulate's (the noise differs: numpy's generator, not Rust's).
    assert abs(ros["min_clearance"] - ref["min_clearance"]) < 1.5e-3
    assert abs(ros["time_to_goal"] - ref["time_to_goal"]) < 0.25
    assert abs(ros["path_length"] - ref["path_length"]) < 0.05 * ref["path_length"]
    assert abs(ros["max_length_change"] - ref["max_length_change"]) < 1e-3


# ------------------------------------------------------------------------- a client of its own


class _Client:
    """A test node that plays the robot: publishes tip readings, obstacles and goals, and waits
    for each tendon_rates answer."""

    def __init__(self) -> None:
        import rclpy
        from geometry_msgs.msg import PointStamped, PoseArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import JointState, PointCloud2
        from visualization_msgs.msg import MarkerArray

        self.context = rclpy.Context()
        self.context.init(domain_id=int(os.environ["ROS_DOMAIN_ID"]))
        self.node = rclpy.create_node("test_client", context=self.context)
        self.ex = SingleThreadedExecutor(context=self.context)
        self.ex.add_node(self.node)
        self.tips = self.node.create_publisher(PoseArray, "tip_sensors", 10)
        self.spheres = self.node.create_publisher(MarkerArray, "obstacles/spheres", 10)
        self.points = self.node.create_publisher(PointCloud2, "obstacles/points", 10)
        self.goal = self.node.create_publisher(PointStamped, "goal", 10)
        self.answers: dict[int, Any] = {}
        self.rates = self.node.create_subscription(JointState, "tendon_rates", self._on_rates, 10)
        self.status: list[Any] = []
        from diagnostic_msgs.msg import DiagnosticArray

        self.node.create_subscription(DiagnosticArray, "status", self.status.append, 10)

    def _on_rates(self, msg: Any) -> None:
        self.answers[msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec] = msg

    def wait_connected(self, timeout: float = 20.0) -> None:
        end = time.monotonic() + timeout
        pubs = (self.tips, self.spheres, self.points, self.goal)
        while time.monotonic() < end:
            if all(p.get_subscription_count() for p in pubs) and self.rates.get_publisher_count():
                self.spin(0.3)
                return
            self.ex.spin_once(timeout_sec=0.05)
        raise AssertionError("the navigator node did not come up")

    def spin(self, seconds: float) -> None:
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.ex.spin_once(timeout_sec=max(end - time.monotonic(), 0.0))

    def ask(self, msg: Any, timeout: float = 5.0) -> Any:
        key = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        self.tips.publish(msg)
        end = time.monotonic() + timeout
        while key not in self.answers:
            if time.monotonic() > end:
                raise AssertionError("no tendon_rates answer")
            self.ex.spin_once(timeout_sec=0.05)
        return self.answers.pop(key)

    def close(self) -> None:
        self.ex.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def test_client_with_its_own_plant_drives_the_navigator(ros_env: dict[str, str]) -> None:
    from continuum_nav.ros.messages import (
        cloud_from_points,
        point_stamped,
        pose_array,
        sphere_markers,
        stamp_from_seconds,
    )
    from sensor_msgs.msg import PointField

    nav = _start_navigator(ros_env, "paper-fig11-10", "--ros-args", "-p", "publish_every:=1")
    client = _Client()
    try:
        client.wait_connected()
        sc = cn.scenarios.get("paper-fig11-10")
        robot = sc.robot()
        limits, rate_limits = robot.tendon_limits, robot.rate_limits
        names = [f"seg{i}_tendon{j}" for i in range(3) for j in range(3)]
        goal = np.array([0.05, -0.03, 0.26])
        sphere = np.array([[-0.03, 0.06, 0.12, 0.025]])
        q = np.zeros(9)
        rng = np.random.default_rng(1)
        k = 0

        def tick(frame: str = "world", tips: Any = None, send_world: bool = True) -> Any:
            nonlocal k, q
            stamp = stamp_from_seconds(1000.0 + 0.01 * k)
            k += 1
            if send_world:
                client.goal.publish(point_stamped(goal, stamp))
                client.spheres.publish(sphere_markers(sphere, stamp))
                client.spin(0.002)
            y = robot.tips(q) + rng.normal(0.0, 1e-3, (3, 3)) if tips is None else tips
            ans = client.ask(pose_array(y, stamp, frame))
            assert (ans.header.stamp.sec, ans.header.stamp.nanosec) == (stamp.sec, stamp.nanosec)
            assert list(ans.name) == names and len(ans.velocity) == 9 and len(ans.position) == 9
            u = np.asarray(ans.velocity)
            assert np.isfinite(u).all() and np.isfinite(ans.position).all()
            assert (np.abs(u) <= rate_limits + 1e-12).all()
            q = np.clip(q + 0.01 * u, limits[:, 0], limits[:, 1])  # the client's own plant
            return u

        first = [tick() for _ in range(5)]
        assert all((u == 0).all() for u in first)  # all zeros until the estimate is ready
        moving = []
        for _ in range(400):
            moving.append(np.abs(tick()).max())
        tip_err = np.linalg.norm(robot.tips(q)[-1] - goal)
        assert max(moving) > 1e-3, "the navigator never moved the robot"
        assert tip_err < sc.goal_tolerance, f"tip {tip_err * 1e3:.1f} mm from the goal"
        clearance = np.linalg.norm(robot.backbone(q, 20) - sphere[0, :3], axis=1).min() - sphere[0, 3] - 0.012
        assert clearance > 0.0

        # Retarget (the robot is ready and moving): then malformed messages get zero rates.
        goal = np.array([-0.04, 0.02, 0.27])
        assert np.abs(tick()).max() > 1e-3
        nan = np.full((3, 3), np.nan)
        for _ in range(2):  # each kind twice: logged once
            assert (tick(tips=robot.tips(q)[:2]) == 0).all()          # wrong count
            assert (tick(tips=nan) == 0).all()                        # NaN everywhere
            assert (tick(frame="base_link") == 0).all()               # wrong frame
        assert np.abs(tick()).max() > 1e-3  # a valid message: navigating again
        # A missing reading (one NaN row) is not malformed: still navigating.
        part = robot.tips(q).copy()
        part[1] = np.nan
        assert np.abs(tick(tips=part)).max() > 1e-3

        # Obstacles in the wrong frame are dropped: the last good world stays (still moving).
        stamp = stamp_from_seconds(2000.0)
        bad = sphere_markers(sphere, stamp, frame="camera")
        client.spheres.publish(bad)
        client.spin(0.05)
        assert np.abs(tick(send_world=False)).max() > 1e-3 and np.abs(tick(send_world=False)).max() > 1e-3
        assert np.abs(tick()).max() > 1e-3
        # A cloud of float64 fields is malformed too: dropped, the robot keeps moving; an empty cloud is valid.
        cloud = cloud_from_points(np.zeros((4, 3)), stamp)
        cloud.fields = [PointField(name=n, offset=8 * i, datatype=PointField.FLOAT64, count=1) for i, n in enumerate("xyz")]
        cloud.point_step, cloud.row_step, cloud.width = 24, 48, 2
        client.points.publish(cloud)
        client.spin(0.05)
        assert np.abs(tick()).max() > 1e-3
        client.points.publish(cloud_from_points(np.zeros((0, 3)), stamp))
        client.spin(0.05)
        assert np.abs(tick()).max() > 1e-3
        client.spin(0.2)
        st = client.status[-1].status[0]
        values = {kv.key: kv.value for kv in st.values}
        assert values["ready"] == "true" and values["active_segments"] == "3"
        assert values["holding"] == "no" and int(values["malformed_messages"]) == 8  # 6 tip messages, 1 marker array, 1 cloud
        assert float(values["closest_clearance"]) > 0.0
    finally:
        client.close()
        err = _stop(nav)
    for text in ("2 poses, expected 3", "every reading is NaN", "frame_id 'base_link'", "frame_id 'camera'",
                 "expected float32 x, y, z"):
        assert err.count(text) == 1, (text, err)


def test_parameters_override_scenario_keys(ros_env: dict[str, str]) -> None:
    from continuum_nav.ros.messages import pose_array, stamp_from_seconds

    # robot.segments:=2 -> the node expects two tip readings and answers with six rates.
    nav = _start_navigator(ros_env, "paper-fig11-8", "--ros-args", "-p", "robot.segments:=2",
                           "-p", "navigator.gain:=2.0", "-r", "tendon_rates:=rates_remapped")
    client = _Client()
    try:
        from sensor_msgs.msg import JointState

        answers: list[Any] = []
        sub = client.node.create_subscription(JointState, "rates_remapped", answers.append, 10)
        end = time.monotonic() + 20
        while not (client.tips.get_subscription_count() and sub.get_publisher_count()) and time.monotonic() < end:
            client.ex.spin_once(timeout_sec=0.05)
        client.spin(0.3)
        robot2 = cn.Robot.uniform(segments=2, length=0.1, tendon_offset=0.01, radius=0.012)
        client.tips.publish(pose_array(robot2.tips(np.zeros(6)), stamp_from_seconds(5.0)))
        end = time.monotonic() + 5
        while not answers and time.monotonic() < end:
            client.ex.spin_once(timeout_sec=0.05)
        assert answers, "no answer on the remapped topic"
        assert list(answers[0].name) == [f"seg{i}_tendon{j}" for i in range(2) for j in range(3)]
    finally:
        client.close()
        _stop(nav)


def test_each_camera_namespace_is_subscribed(ros_env: dict[str, str]) -> None:
    """-p cameras:=[...] reaches the node through the CLI: depth, camera_info and pose under each
    namespace, none under the default ``camera``."""
    nav = _start_navigator(ros_env, "paper-fig11-8", "--ros-args", "-p", "cameras:=[front,/rig/side]")
    client = _Client()
    try:
        want = {f"{ns}/{t}" for ns in ("/front", "/rig/side") for t in ("depth", "camera_info", "pose")}
        got: set[str] = set()
        end = time.monotonic() + 20
        while not want <= got and time.monotonic() < end:
            client.ex.spin_once(timeout_sec=0.1)
            try:
                got = {name for name, _ in client.node.get_subscriber_names_and_types_by_node("continuum_nav", "/")}
            except Exception:  # noqa: BLE001 - the node is not in the graph yet
                got = set()
        assert want <= got, sorted(got)
        assert not any(name.startswith("/camera/") for name in got), sorted(got)
        # Answered once before the SIGINT: the subscriptions exist before the node spins, and a
        # SIGINT during its start-up exits 130 (Python's default), not the clean stop checked here.
        from continuum_nav.ros.messages import pose_array, stamp_from_seconds

        client.wait_connected()
        robot = cn.Robot.uniform()
        assert len(client.ask(pose_array(robot.tips(np.zeros(9)), stamp_from_seconds(1.0)), timeout=20.0).velocity) == 9
    finally:
        client.close()
        _stop(nav)


@pytest.mark.parametrize("param, expect", [
    ("navigator.gain:=-1.0", "parameter navigator.gain:=-1.0: navigator.gain: expected a non-negative finite number, got -1"),
    ("navigator.gian:=1.0", "parameter navigator.gian:=1.0: navigator.gian: unknown field 'gian', expected one of"),
    ("sensor.noise:=loud", "parameter sensor.noise:='loud': sensor.noise: "),
    ("dt.x:=1", "parameter dt.x: dt is not a table of the scenario"),
    ("publish_every:=-3", "parameter publish_every: expected a tick count >= 0"),
    ("cameras:=[front,front]", "parameter cameras: expected a list of distinct topic namespaces, one per depth camera"),
    ("camera_sync_timeout:=0.0", "parameter camera_sync_timeout: expected seconds > 0, got 0.0"),
])
def test_bad_parameters_are_one_line_errors(ros_env: dict[str, str], param: str, expect: str) -> None:
    r = subprocess.run(_cmd("navigator", "paper-fig11-8", "--ros-args", "-p", param), env=ros_env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("continuum-nav: error: " + expect), r.stderr


def test_sim_duration_past_the_scenarios_end(ros_env: dict[str, str], tmp_path: Path) -> None:
    """--duration longer than the scenario's runs that long (the session ends at its duration:
    the sim sets it); with no navigator every tick is a missed command, each timed."""
    out = tmp_path / "m.json"
    sc = cn.scenarios.get("paper-fig11-8")
    r = subprocess.run(_cmd("sim", "paper-fig11-8", "--rate", "0", "--duration", f"{sc.duration + 0.5:g}", "--wait", "0",
                            "--answer-timeout", "0.001", "--metrics-out", str(out), "--quiet"),
                       env=ros_env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    m = json.loads(out.read_text())
    assert m["ticks"] == sc.n_ticks + 50 and m["missed_commands"] == m["ticks"] and m["answered"] == 0
    assert [t["tick"] for t in m["missed_ticks"]] == list(range(m["ticks"]))
    assert m["late_answer_latency_ms"] == [] and m["start_unix"] > 1e9


def test_bad_cli_input_is_one_line(ros_env: dict[str, str]) -> None:
    for args, expect in (((("sim", "no-such-scenario")), "unknown scenario 'no-such-scenario'"),
                         (("navigator", "--ros-args", "-p", "nonsense"), "--ros-args: failed to initialize rcl")):
        r = subprocess.run(_cmd(*args), env=ros_env, capture_output=True, text=True, timeout=60)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip() and not ln.startswith("[ERROR]")]
        assert r.returncode == 2 and len(lines) == 1 and expect in lines[0], r.stderr


def test_environment_is_repaired_without_the_wheels_bootstrap(ros_env: dict[str, str]) -> None:
    """Started with no ROS library path and the wheels' bootstrap disabled, the command still
    loads rclpy (it re-executes itself once with the path): it gets as far as the parameter check."""
    env = {k: v for k, v in ros_env.items() if k not in ("LD_LIBRARY_PATH", "CONTINUUM_NAV_ROS_ENV")}
    env["_ROS_WHEELS_BOOTSTRAP_COMPLETE"] = "1"
    r = subprocess.run(_cmd("navigator", "--ros-args", "-p", "navigator.gain:=-2.0"), env=env,
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "parameter navigator.gain:=-2.0" in r.stderr, r.stderr
    env["CONTINUUM_NAV_ROS_ENV"] = "1"  # no re-execution: rclpy cannot load, and says so
    r = subprocess.run([sys.executable, "-c", "import rclpy"], env=env, capture_output=True, text=True, timeout=60)
    assert r.returncode != 0 and ".so" in r.stderr


# ----------------------------------------------------------------- managed node, real time, MCAP


def _call(client: _Client, srv: Any, req: Any, timeout: float = 10.0, resend: float | None = None) -> Any:
    """The service's answer to ``req`` within ``timeout`` s. ``resend``: send the request again
    after that many seconds without an answer, for a request whose repetition changes nothing
    (a query): ``service_is_ready`` matches the request topic only, and a first request sent
    before the server's reply writer has matched this client's reader gets no answer."""
    end = time.monotonic() + timeout
    while not srv.service_is_ready():
        if time.monotonic() > end:
            raise AssertionError(f"service {srv.srv_name} not available")
        client.ex.spin_once(timeout_sec=0.05)
    fut = srv.call_async(req)
    sent = time.monotonic()
    while not fut.done():
        if time.monotonic() > end:
            raise AssertionError(f"no answer from {srv.srv_name}")
        if resend is not None and time.monotonic() - sent > resend:
            fut, sent = srv.call_async(req), time.monotonic()
        client.ex.spin_once(timeout_sec=0.05)
    return fut.result()


def test_managed_navigator_follows_its_lifecycle_over_dds(ros_env: dict[str, str]) -> None:
    """--managed: unconfigured until change_state; configure reads the parameters set meanwhile
    (a bad one fails the transition), inactive answers nothing, active answers on both command
    topics (the Float64MultiArray the same rates as the JointState), deactivate and shutdown send
    zero rates, cleanup removes the subscriptions, shutdown ends the process (status 0).
    Started with --realtime 50 --cpu 0: the node says what it runs under."""
    from lifecycle_msgs.msg import State, Transition
    from lifecycle_msgs.srv import ChangeState, GetState
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray

    from continuum_nav.ros.messages import pose_array, stamp_from_seconds

    nav = _start_navigator(ros_env, "paper-fig11-10", "--managed", "--realtime", "50", "--cpu", "0",
                           "--ros-args", "-p", "publish_every:=1")
    client = _Client()
    node = client.node
    change = node.create_client(ChangeState, "continuum_nav/change_state")
    get = node.create_client(GetState, "continuum_nav/get_state")
    setp = node.create_client(SetParameters, "continuum_nav/set_parameters")
    arrays: list[Any] = []
    node.create_subscription(Float64MultiArray, "tendon_rates/array", arrays.append, 100)
    rates: list[Any] = []
    node.create_subscription(JointState, "tendon_rates", rates.append, 100)
    robot = cn.scenarios.get("paper-fig11-10").robot()
    q = np.zeros(9)
    k = 0

    def state() -> tuple[int, str]:
        s = _call(client, get, GetState.Request(), resend=2.0).current_state
        return s.id, s.label

    def transition(tid: int) -> bool:
        return _call(client, change, ChangeState.Request(transition=Transition(id=tid))).success

    def gain(value: float) -> None:
        p = Parameter(name="navigator.gain", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=value))
        assert _call(client, setp, SetParameters.Request(parameters=[p])).results[0].successful

    def tips() -> Any:
        nonlocal k
        k += 1
        return pose_array(robot.tips(q), stamp_from_seconds(500.0 + 0.01 * k))

    def silent(seconds: float = 0.6) -> None:  # tips published, no answer on either command topic
        rates.clear()
        arrays.clear()
        client.answers.clear()
        client.tips.publish(tips())
        client.spin(seconds)
        assert not rates and not arrays and not client.answers

    try:
        assert state() == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
        assert client.tips.get_subscription_count() == 0  # nothing but the services yet
        gain(-1.0)  # accepted while unconfigured, read (and rejected) by configure
        assert not transition(Transition.TRANSITION_CONFIGURE)
        assert state() == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
        gain(2.0)
        assert transition(Transition.TRANSITION_CONFIGURE)
        assert state() == (State.PRIMARY_STATE_INACTIVE, "inactive")
        client.wait_connected()
        silent()
        client.spin(0.2)
        values = {kv.key: kv.value for kv in client.status[-1].status[0].values}
        assert values["active"] == "false" and values["mode"] == "inactive"

        assert transition(Transition.TRANSITION_ACTIVATE)
        assert state() == (State.PRIMARY_STATE_ACTIVE, "active")
        moving = 0.0
        for _ in range(200):  # the client's own plant, until the estimate is ready and it moves
            arrays.clear()
            ans = client.ask(tips())
            end = time.monotonic() + 5
            while not arrays and time.monotonic() < end:  # the array follows the JointState
                client.ex.spin_once(timeout_sec=0.05)
            u = np.asarray(ans.velocity)
            assert arrays and np.array_equal(np.asarray(arrays[-1].data), u)
            q = q + 0.01 * u
            moving = max(moving, float(np.abs(u).max()))
            if moving > 1e-3:
                break
        assert moving > 1e-3, "the active navigator never moved the robot"

        rates.clear()
        assert transition(Transition.TRANSITION_DEACTIVATE)
        client.spin(0.5)
        assert rates and not np.asarray(rates[-1].velocity).any()  # zero rates on deactivate
        assert state() == (State.PRIMARY_STATE_INACTIVE, "inactive")
        silent()

        assert transition(Transition.TRANSITION_CLEANUP)
        assert state() == (State.PRIMARY_STATE_UNCONFIGURED, "unconfigured")
        end = time.monotonic() + 10
        while client.tips.get_subscription_count() and time.monotonic() < end:
            client.spin(0.1)
        assert client.tips.get_subscription_count() == 0, "cleanup left the tip_sensors subscription"

        assert transition(Transition.TRANSITION_CONFIGURE) and transition(Transition.TRANSITION_ACTIVATE)
        client.wait_connected()
        assert len(client.ask(tips()).velocity) == 9
        rates.clear()
        assert transition(Transition.TRANSITION_ACTIVE_SHUTDOWN)
        client.spin(0.5)
        assert rates and not np.asarray(rates[-1].velocity).any()  # zero rates on shutdown
        _, err = nav.communicate(timeout=30)  # finalized: the process ends by itself
        assert nav.returncode == 0, err
    finally:
        client.close()
        if nav.poll() is None:
            _stop(nav)
    assert "configure: parameter navigator.gain:=-1.0: navigator.gain: expected a non-negative finite number" in err
    sched = "SCHED_FIFO 50, CPUs 0; unconfigured" if os.geteuid() == 0 else "--realtime 50: SCHED_FIFO not permitted"
    assert sched in err, err


@pytest.mark.parametrize("args, expect", [
    (("--realtime", "-1"), "--realtime: expected a SCHED_FIFO priority 1..99 (ros2_control uses 50; 0: the default "
                           "scheduler), got -1"),
    (("--realtime", "100"), "--realtime: expected a SCHED_FIFO priority 1..99"),
    (("--cpu", "9999"), "--cpu: expected a CPU index 0.."),
])
def test_bad_realtime_options_are_one_line_errors(ros_env: dict[str, str], args: tuple[str, ...], expect: str) -> None:
    for node in ("navigator", "sim"):
        r = subprocess.run(_cmd(node, "paper-fig11-8", *args), env=ros_env, capture_output=True, text=True, timeout=60)
        lines = [ln for ln in r.stderr.splitlines() if ln.strip()]
        assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith("continuum-nav: error: " + expect), r.stderr


def test_realtime_not_permitted_is_a_warning(monkeypatch: pytest.MonkeyPatch) -> None:
    """Where SCHED_FIFO (or the CPU) is refused, one line each and nothing raised; where it is
    granted (a child process: this one keeps its scheduling), the thread runs under it."""
    from continuum_nav.ros import realtime

    def refuse(*_a: Any) -> None:
        raise PermissionError(1, "Operation not permitted")

    monkeypatch.setattr(os, "sched_setscheduler", refuse)
    monkeypatch.setattr(os, "sched_setaffinity", refuse)
    assert realtime.apply(50, 0) == ["--cpu 0: not applied (Operation not permitted); running on every CPU",
                                     "--realtime 50: SCHED_FIFO not permitted (Operation not permitted); "
                                     "running on the default scheduler"]
    assert realtime.apply(None, None) == []
    # the default: FIFO 50 on a PREEMPT_RT kernel only; 0 turns it off anywhere
    monkeypatch.setattr(realtime, "realtime_kernel", lambda: True)
    assert realtime.default_priority(None) == 50 and realtime.default_priority(0) is None
    assert realtime.default_priority(7) == 7
    monkeypatch.setattr(realtime, "realtime_kernel", lambda: False)
    assert realtime.default_priority(None) is None and realtime.default_priority(50) == 50
    monkeypatch.undo()
    code = ("from continuum_nav.ros import realtime; w = realtime.apply(7, 0); "
            "print(w[0] if w else realtime.describe())")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       env=dict(os.environ, PYTHONPATH=_package_path(os.environ)))
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() in ("SCHED_FIFO 7, CPUs 0", "--realtime 7: SCHED_FIFO not permitted (Operation not permitted); "
                                "running on the default scheduler"), r.stdout


def test_recorded_mcap_offers_each_topics_qos(tmp_path: Path) -> None:
    """The MCAP log (write_mcap: `run --mcap`, the sim's --mcap) names each channel's offered QoS the way ros2 bag does:
    /tf_static transient-local (latched on playback), the rest volatile, all reliable; read back
    with the mcap reader, the values are rclpy's own enum values."""
    import yaml
    from mcap.reader import make_reader
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, LivelinessPolicy, ReliabilityPolicy

    from continuum_nav.mcaplog import write_mcap

    path = tmp_path / "run.mcap"
    write_mcap(cn.simulate(apply_overrides(cn.scenarios.get("paper-fig11-8"), {"duration": 0.2})), path)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    qos = {ch.topic: yaml.safe_load(ch.metadata["offered_qos_profiles"]) for ch in summary.channels.values()}
    assert "/tf_static" in qos and "/tf" in qos and "/tendons/command" in qos
    for topic, profiles in qos.items():
        assert len(profiles) == 1, topic
        p = profiles[0]
        assert p["reliability"] == ReliabilityPolicy.RELIABLE.value and p["history"] == HistoryPolicy.KEEP_LAST.value
        assert p["liveliness"] == LivelinessPolicy.AUTOMATIC.value and p["avoid_ros_namespace_conventions"] is False
        want = DurabilityPolicy.TRANSIENT_LOCAL if topic == "/tf_static" else DurabilityPolicy.VOLATILE
        assert p["durability"] == want.value, topic
        assert p["depth"] == (1 if topic == "/tf_static" else 10)
        for key in ("deadline", "lifespan", "liveliness_lease_duration"):
            assert p[key] == {"sec": 0, "nsec": 0}, (topic, key)


# ------------------------------------------------------------------------------ without DDS


def test_obstacle_motion_matches_the_rust_loop() -> None:
    for name in cn.scenarios.names():
        sc = cn.scenarios.get(name)
        r = cn.simulate(sc)
        obstacles = sc.to_dict()["obstacles"]
        if not obstacles:
            continue
        got = np.stack([obstacle_centers(obstacles, t) for t in r.t])
        np.testing.assert_allclose(got, r.spheres, atol=1e-12, err_msg=name)


def test_goal_sequence_matches_the_rust_loop() -> None:
    for name in ("cluttered-points", "paper-fig11-7"):
        sc = cn.scenarios.get(name)
        r = cn.simulate(sc)
        g = GoalSequence(sc.to_dict()["goals"])
        got = []
        for t, e in zip(r.t, r.tip_error):
            got.append(g.target(float(t))[0])
            g.advance(float(t), float(e), sc.goal_tolerance)
        np.testing.assert_allclose(np.array(got), r.goals, atol=1e-12, err_msg=name)


def test_world_with_the_rust_objects_matches_simulate() -> None:
    """The sim node's plant side, closed in-process with the navigator's objects."""
    from continuum_nav.ros.navigator_node import build_estimator, build_navigator

    sc = cn.scenarios.get("paper-fig11-11")
    w = World(sc, record=True)
    ekf, nav = build_estimator(sc), build_navigator(sc, w.goals.target(0.0)[0])
    assert nav.method == sc.method
    # the node's loop: the tracker's velocities and memory, then navigation or safe mode
    supervisor, tracker = cn.Supervisor(ekf.state, sc.dt), cn.SphereTracker(**sc.to_dict()["tracker"])
    u = np.zeros(9)
    for _ in range(sc.n_ticks):
        y, seen, goal, _ = w.observe()
        ekf.step(u, y)
        nav.goal = goal
        rows, vel, _ = tracker.update(seen, sc.dt)
        u, _ = supervisor.command(ekf, nav, cn.Spheres(rows, velocities=vel))
        w.apply(u)
    m, ref = w.metrics(), cn.simulate(sc).metrics
    assert m["reached"] and ref["reached"] and not m["collided"]
    assert abs(m["min_clearance"] - ref["min_clearance"]) < 1e-3
    assert abs(m["time_to_goal"] - ref["time_to_goal"]) < 0.2
    assert w.result().n_ticks == sc.n_ticks


@pytest.mark.parametrize("name", ["paper-fig11-11", "cluttered-points", "paper-fig11-8"])
def test_world_closed_by_the_controller_half_is_the_simulated_run(name: str) -> None:
    """The sim node's world and cn.Controller (the session's controller half) closed in-process
    are cn.simulate, bit for bit: one loop, split in two."""
    sc = cn.scenarios.get(name)
    w, ctrl = World(sc, record=True), cn.Controller(sc)
    while not w.finished:
        o = w.session.observe()
        seen = cn.PointCloud(o["points"]) if len(o["points"]) else cn.Spheres(o["spheres"])
        u, _ = ctrl.tick(o["readings"], seen, o["goal"], o["goal_velocity"])
        w.apply(u)
    ref = cn.simulate(sc)
    r = w.result()
    np.testing.assert_array_equal(r.q_true, ref.q_true)
    np.testing.assert_array_equal(r.commands, ref.commands)
    np.testing.assert_array_equal(r.clearance, ref.clearance)
    m = w.metrics()
    for k in ("collided", "reached", "min_clearance", "final_tip_error", "ticks", "held", "success"):
        assert m[k] == ref.metrics[k], k


def test_sensor_faults_follow_the_sensor_table() -> None:
    d = cn.scenarios.get("paper-fig11-10").to_dict()
    d["sensor"].update(dropout=0.2, outlier_rate=0.1, outlier_scale=0.05, noise=1e-3)
    w = World(cn.Scenario.from_dict(d), seed=3)
    ys, tips = [], []
    for _ in range(3000):
        y, *_ = w.observe()
        ys.append(y)
        tips.append(w.robot.tips(w.q))
        w.apply(np.zeros(9))
    ys, tips = np.array(ys), np.array(tips)
    missing = np.isnan(ys).all(axis=2)
    assert abs(missing.mean() - 0.2) < 0.02
    err = np.linalg.norm(ys - tips, axis=2)[~missing]
    assert abs((err > 0.01).mean() - 0.1) < 0.02  # outliers: tens of mm; noise: ~1.7 mm
    assert 1.3e-3 < np.median(err) < 2.0e-3


def test_point_cloud_decoding_is_vectorised_and_exact() -> None:
    from continuum_nav.ros.messages import (
        Malformed,
        cloud_from_points,
        points_from_cloud,
        stamp_from_seconds,
    )
    from sensor_msgs.msg import PointCloud2, PointField

    pts = np.random.default_rng(0).normal(size=(500, 3))
    msg = cloud_from_points(pts, stamp_from_seconds(1.0))
    np.testing.assert_allclose(points_from_cloud(msg), pts.astype(np.float32))
    # x y z among other fields, padded points, two padded rows, big-endian, NaN holes dropped.
    rec = np.zeros((2, 3), dtype=[("i", ">f4"), ("z", ">f4"), ("x", ">f4"), ("y", ">f4"), ("pad", "V4")])
    rec["x"], rec["y"], rec["z"] = [[1, 2, np.nan], [4, 5, 6]], 7.0, 8.0
    rows = np.zeros((2, rec.itemsize * 3 + 8), dtype=np.uint8)
    rows[:, :rec.itemsize * 3] = rec.view(np.uint8).reshape(2, -1)
    m = PointCloud2()
    m.header.frame_id = "world"
    m.height, m.width, m.is_bigendian, m.point_step, m.row_step = 2, 3, True, rec.itemsize, rows.shape[1]
    m.fields = [PointField(name=n, offset=4 * i, datatype=PointField.FLOAT32, count=1) for i, n in enumerate(["i", "z", "x", "y"])]
    m.data = rows.tobytes()
    got = points_from_cloud(m)
    np.testing.assert_allclose(got, [[1, 7, 8], [2, 7, 8], [4, 7, 8], [5, 7, 8], [6, 7, 8]])
    m.header.frame_id = "map"
    with pytest.raises(Malformed, match="frame_id 'map'"):
        points_from_cloud(m)


def test_overrides_reach_the_scenario() -> None:
    sc = cn.scenarios.get("paper-fig11-8")
    node, over = split_parameters({"navigator.gain": 2, "use_sim_time": False, "frame_id": "/base",
                                   "goals": '[{"position": [0.01, 0.02, 0.25]}]', "sensor.noise": 0.002})
    assert node == {"frame_id": "base", "publish_every": 5, "goal": None, "watchdog_timeout": None,
                    "cameras": ["camera"], "camera_sync_timeout": 0.1}
    d = apply_overrides(sc, over).to_dict()
    assert d["navigator"]["gain"] == 2.0 and d["sensor"]["noise"] == 0.002
    assert d["goals"] == [{"position": [0.01, 0.02, 0.25]}]
    assert d["navigator"]["method"] == "electric"  # the rest stays the scenario's
    with pytest.raises(OverrideError, match=r"^parameter goals: expected JSON"):
        apply_overrides(sc, {"goals": "[{"})


# ------------------------------------------------------------------------ examples as typed


def _bash_block(path: Path, after: str) -> str:
    text = path.read_text()
    start = text.index("```bash\n", text.index(after)) + len("```bash\n")
    return text[start:text.index("```", start)]


def test_ros_examples_work_as_typed(ros_env: dict[str, str], tmp_path: Path) -> None:
    """The README's ROS block and docs/ros.md's are the same lines, and they run as typed (in a
    domain of this test's own and with `continuum-nav` on PATH): both sims reach every goal."""
    root = Path(__file__).resolve().parents[1]
    block = _bash_block(root / "README.md", "## ROS 2")
    assert block == _bash_block(root / "docs" / "ros.md", "# ROS 2 interface")
    assert "ROS_DOMAIN_ID=42" in block
    script = block.replace("ROS_DOMAIN_ID=42", f"ROS_DOMAIN_ID={ros_env['ROS_DOMAIN_ID']}")
    bindir = tmp_path / "bin"
    bindir.mkdir()
    shim = bindir / "continuum-nav"
    shim.write_text(f"#!/bin/sh\nexec {sys.executable} -m continuum_nav.cli \"$@\"\n")
    shim.chmod(0o755)
    env = dict(ros_env, PATH=f"{bindir}{os.pathsep}{ros_env.get('PATH', '')}",
               PYTHONPATH=_package_path(ros_env))
    r = subprocess.run(["bash", "-e", "-c", script], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=400)
    assert r.returncode == 0, r.stdout + r.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["reached"] and not m["collided"] and m["scenario"] == "paper-fig11-8"
    assert (tmp_path / "run.mcap").stat().st_size > 0
    assert "cluttered-points: " in r.stdout and "reached True, collided False" in r.stdout.split("cluttered-points: ")[1]
