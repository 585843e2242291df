"""The live navigator node ``continuum_nav``: tip readings in, tendon rates out, one control tick
per ``tip_sensors`` message. The topic, service and parameter tables are in docs/ros.md.

A tick: one ``MultistageEKF.step`` (with the rates sent in the previous answer, which the plant
applied over the tick), then one ``Supervisor.command`` (the same as ``simulate``'s): while the
estimate is trusted (ready and no health flag), the navigator's command on the latest obstacles
and goal; otherwise its safe mode (docs/safety.md "Safe mode") on the dead-reckoned state: hold
while nothing is near, back away from what approaches. Sphere markers go through the core's
``SphereTracker`` (velocities, and memory of spheres that drop out of a message for the
scenario's ``[tracker]`` time, with a growing margin).

No input stops the node, and none reaches the core unchecked:

- every message is validated (frame, count, finite, layout; ranges by the core types it builds:
  ``Spheres``, ``PointCloud``, the navigator's goal), and a bad one is logged (at most once per
  kind every 10 s) and dropped: the last good obstacles and goal stay in force; a bad tip message
  is answered with zero rates (the estimator still predicts with the last rates);
- an unexpected error in a callback is logged with its type, answered with zero rates at once,
  and holds the robot (zero rates) until that topic delivers a good message again;
- the watchdog publishes zero rates while no tip reading has come for ``watchdog_timeout``
  seconds, and the node publishes zero rates before it stops (:meth:`NavigatorNode.stop`).

The answer never holds a NaN or a rate beyond ``Robot.rate_limits``.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseArray, PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import CameraInfo, Image, JointState, PointCloud2
from std_msgs.msg import Float64MultiArray
from visualization_msgs.msg import MarkerArray

from .messages import (
    Malformed,
    backbone_markers,
    diagnostics,
    float64_array,
    goal_from_point,
    joint_names,
    joint_state,
    points_from_cloud,
    positions_from_pose_array,
    segment_poses,
    spheres_from_markers,
    stamp_from_seconds,
    stamp_or_none,
)
from .camera import CameraInput
from .ratelog import RateLimitedLog

from .builders import build_estimator, build_navigator, first_goal

__all__ = ["NavigatorNode", "build_estimator", "build_navigator", "first_goal"]

QOS_DEPTH = 10
#: Sphere identities remembered before the tracker starts afresh (bounds the memory).
MAX_SPHERE_KEYS = 100_000
#: Seconds between two log lines of one kind of bad input.
LOG_PERIOD = 10.0


class NavigatorNode:
    """The navigator's subscriptions, publishers, services and per-tick logic on an rclpy ``node``.

    Args:
        node: the rclpy node (named ``continuum_nav`` by the CLI).
        scenario: robot, estimator and navigator settings; its first goal is the goal until a
            ``goal`` message (or the ``goal`` parameter) sets another.
        frame_id: the frame every input must be in.
        publish_every: ``backbone``, ``shape`` and ``status`` every this many ticks (0: never).
        watchdog_timeout: seconds without a tip reading after which zero rates are published
            (every that many seconds while it lasts); None: 10 ticks; 0: no watchdog.
        goal: (3,) initial goal [m] instead of the scenario's first.
        cameras: the depth cameras' topic namespaces (N/depth, N/camera_info, N/pose each), in
            the order of their slots in the one camera map (:mod:`.camera`).
        camera_sync_timeout: seconds a held depth image waits for the other cameras' images.
        services: offer the reset, pause and parameter services (docs/ros.md).
        active: answer tip readings with commands; False (a lifecycle node that is configured
            but not active): the estimator keeps tracking the readings (with zero rates, what
            the actuators were last sent), views and status go on, nothing is published on the
            command topics and the watchdog is quiet (:mod:`.lifecycle`).
    """

    def __init__(self, node: Node, scenario: Any, frame_id: str = "world", publish_every: int = 5,
                 watchdog_timeout: float | None = None, goal: Any = None, services: bool = True,
                 active: bool = True, cameras: Sequence[str] = ("camera",), camera_sync_timeout: float = 0.1):
        import continuum_nav as cn

        self._cn = cn
        self.node = node
        self.scenario = scenario
        self.robot = scenario.robot()
        self.n = self.robot.n_segments
        self.dt = float(scenario.dt)
        self.frame = frame_id
        self.publish_every = int(publish_every)
        self.watchdog_timeout = 10.0 * self.dt if watchdog_timeout is None else float(watchdog_timeout)
        self.ekf = build_estimator(scenario)
        self.nav = build_navigator(scenario, first_goal(scenario) if goal is None else np.asarray(goal, dtype=np.float64))
        self.max_tip_speed = float(self.nav.gains["max_tip_speed"])
        self.rate_limits = np.asarray(self.robot.rate_limits, dtype=np.float64)
        self.radii = np.asarray(self.robot.radii, dtype=np.float64)
        self.sigmas = np.arange(1, self.n + 1, dtype=np.float64)
        self.names = joint_names(self.n)
        self.zeros = np.zeros(3 * self.n)
        self.nan_tips = np.full((self.n, 3), np.nan)
        self.u_prev = self.zeros.copy()
        self.q_last = self.zeros.copy()
        self.ticks = 0
        self.malformed = 0
        self.faults = 0
        self.paused = False
        self.active = bool(active)
        self.stale = False
        self.holds: dict[str, str] = {}
        self.info: dict[str, Any] | None = None
        self.log = RateLimitedLog(node.get_logger(), LOG_PERIOD)
        self.tracker = cn.SphereTracker(**(scenario.to_dict().get("tracker") or {}))
        self._key_ids: dict[tuple[str, int], int] = {}
        self._next_id = 0
        self._spheres_t: float | None = None
        self._cloud_t: float | None = None
        # navigation on a trusted estimate, else safe mode on the dead-reckoned state (as simulate)
        self.supervisor = cn.Supervisor(self.ekf.state, self.dt)
        self.mode = "hold"
        self._spheres: Any = None
        self._cloud: Any = None
        self._camera_cloud: Any = None
        #: the depth cameras and their one map (N/depth, N/camera_info, N/pose per namespace N)
        self.camera = CameraInput(cn, self.robot, ((scenario.to_dict().get("sensor") or {}).get("map")),
                                  names=cameras, sync_timeout=camera_sync_timeout)
        self._obstacles: Any = None
        self._goal_prev: tuple[np.ndarray, float] | None = None
        self._last_tip: float | None = None  # monotonic time of the last tip message
        # Obstacle and goal subscriptions first: when a tick's messages are ready together the
        # executor serves them in creation order, so the tick uses this tick's obstacles.
        #: topic -> the callback its subscription runs (each catches everything it can raise)
        kinds: dict[str, Any] = {"obstacles/spheres": MarkerArray, "obstacles/points": PointCloud2}
        self.callbacks: dict[str, Callable[[Any], None]] = {
            "obstacles/spheres": self._guard("obstacles/spheres", self._on_spheres),
            "obstacles/points": self._guard("obstacles/points", self._on_points),
        }
        for i, cam in enumerate(self.camera.cameras):
            for topic, kind, fn in ((f"{cam.name}/camera_info", CameraInfo, functools.partial(self.camera.on_info, i)),
                                    (f"{cam.name}/pose", PoseStamped, functools.partial(self._on_camera_pose, i)),
                                    (f"{cam.name}/depth", Image, functools.partial(self._on_depth, i))):
                self.callbacks[topic], kinds[topic] = self._guard(topic, fn), kind
        self.callbacks.update(goal=self._guard("goal", self._on_goal), tip_sensors=self._on_tips)
        kinds.update(goal=PointStamped, tip_sensors=PoseArray)
        #: fuses the held depth images once their wait is over (each tick, after the answer)
        self._poll_cameras = self._guard("cameras", self._fuse_cameras)
        self.subscriptions = [node.create_subscription(kinds[topic], topic, fn, QOS_DEPTH) for topic, fn in self.callbacks.items()]
        self.pub_rates = node.create_publisher(JointState, "tendon_rates", QOS_DEPTH)
        self.pub_array = node.create_publisher(Float64MultiArray, "tendon_rates/array", QOS_DEPTH)
        self.pub_backbone = node.create_publisher(MarkerArray, "backbone", QOS_DEPTH)
        self.pub_shape = node.create_publisher(PoseArray, "shape", QOS_DEPTH)
        self.pub_status = node.create_publisher(DiagnosticArray, "status", QOS_DEPTH)
        self.watchdog = (node.create_timer(self.watchdog_timeout, self._guard("watchdog", self._on_watchdog))
                         if self.watchdog_timeout > 0 else None)
        self.services = None
        if services:
            from .services import NavigatorServices

            self.services = NavigatorServices(self)

    # ------------------------------------------------------------------------------ helpers

    def _drop(self, topic: str, e: Malformed) -> None:
        """A message that cannot be used: counted, logged (rate-limited), dropped."""
        self.malformed += 1
        self.log.report((topic, e.kind), f"{e} (dropped)")

    def _fault(self, topic: str, e: BaseException) -> None:
        """An unexpected error in a callback: zero rates now, and on every tick until ``topic``
        delivers a good message again (the watchdog's faults hold nothing: it runs again)."""
        self.faults += 1
        self.log.report(("fault", topic, type(e).__name__),
                         f"{topic}: unexpected {type(e).__name__}: {' '.join(str(e).split())[:300]}; holding (zero rates)")
        if topic not in ("watchdog", "tip_sensors"):
            self.holds[topic] = f"internal error ({type(e).__name__})"
        self.u_prev = self.zeros
        self.mode = "hold"
        self.publish_zero()

    def _guard(self, topic: str, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """``fn`` as a callback that never raises: Malformed -> dropped, anything else -> _fault."""

        def callback(msg: Any = None) -> None:
            try:
                fn(msg)
            except Malformed as e:
                self._drop(topic, e)
            except Exception as e:  # noqa: BLE001 - the node must outlive any bug or input
                try:
                    self._fault(topic, e)
                except Exception:  # noqa: BLE001, S110 - publishing failed too (shutdown): nothing left to do
                    pass  # pragma: no cover

        return callback

    def _release(self, topic: str) -> None:
        if self.holds.pop(topic, None) is not None:
            self.node.get_logger().info(f"{topic}: valid again")

    def _rebuild_obstacles(self) -> None:
        parts = [o for o in (self._spheres, self._cloud, self._camera_cloud) if o is not None]
        self._obstacles = None if not parts else parts[0] if len(parts) == 1 else parts

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    def publish_zero(self) -> None:
        """Zero rates on both command topics, stamped now (the watchdog, a fault, a stop)."""
        stamp = self.node.get_clock().now().to_msg()
        self.pub_rates.publish(joint_state(self.names, self.q_last, self.zeros, stamp))
        self.pub_array.publish(float64_array(self.zeros))

    def stop(self, timeout: float = 0.5) -> None:
        """Publishes zero rates and waits (at most ``timeout`` s) until the matched subscribers
        have them: call before the node is destroyed."""
        self.u_prev = self.zeros
        self.publish_zero()
        for pub in (self.pub_rates, self.pub_array):
            pub.wait_for_all_acked(timeout=_duration(timeout))

    def deactivate(self) -> None:
        """Stops commanding: zero rates now (acknowledged, as :meth:`stop`), none after."""
        self.stop()
        self.active = False

    def destroy(self) -> None:
        """Removes every subscription, publisher, timer and service this object made on the node
        (a lifecycle cleanup: the node itself stays)."""
        node = self.node
        if self.services is not None:
            self.services.destroy()
            self.services = None
        for sub in self.subscriptions:
            node.destroy_subscription(sub)
        self.subscriptions = []
        if self.watchdog is not None:
            node.destroy_timer(self.watchdog)
            self.watchdog = None
        for name in ("pub_rates", "pub_array", "pub_backbone", "pub_shape", "pub_status"):
            node.destroy_publisher(getattr(self, name))

    def reset_world(self) -> None:
        """Forgets the tracked spheres and their identities (a new tracker of the same settings);
        the camera map keeps its cells (they decay by its own ``persistence``)."""
        self.tracker = self._cn.SphereTracker(**(self.scenario.to_dict().get("tracker") or {}))
        self._key_ids.clear()
        self._next_id = 0
        self._spheres_t = None
        self._cloud_t = None

    def set_goal(self, g: np.ndarray, velocity: np.ndarray | None = None) -> None:
        """Sets the navigator's goal [m] (and its velocity [m/s], default zero); the core's
        ranges apply (ValueError names the bad one), and nothing changes when it raises."""
        v = np.zeros(3) if velocity is None else velocity
        old = np.asarray(self.nav.goal, dtype=np.float64)
        self.nav.goal = g
        try:
            self.nav.goal_velocity = v
        except ValueError:
            self.nav.goal = old
            raise

    # ---------------------------------------------------------------------------- callbacks

    def _on_spheres(self, msg: MarkerArray) -> None:
        keys, rows, stamp = spheres_from_markers(msg, self.frame)
        try:
            spheres = self._cn.Spheres(rows) if len(rows) else None  # the core's ranges, before the tracker
        except ValueError as e:
            raise Malformed("sphere range", f"obstacles/spheres: {' '.join(str(e).split())}") from None
        # (ns, id) -> the tracker's integer key: known keys keep theirs, new ones count on
        ids: list[int] = []
        new: dict[tuple[str, int], int] = {}
        nxt = self._next_id
        for k in keys:
            if k in new or (k in self._key_ids and self._key_ids[k] in ids):
                raise Malformed("sphere key", f"obstacles/spheres: two markers are {k[0]}/{k[1]} (ns/id)")
            if k not in self._key_ids:
                new[k], nxt = nxt, nxt + 1
            ids.append(self._key_ids[k] if k in self._key_ids else new[k])
        t = self._now() if stamp is None else stamp
        dt = 0.0 if self._spheres_t is None else min(max(t - self._spheres_t, 0.0), 1e6)
        try:
            rows_t, vel, _ages = self.tracker.update(rows, dt, keys=ids)
            tracked = (self._cn.Spheres(rows_t, velocities=vel, speed_uncertainty=self.tracker.speed_uncertainty)
                       if len(rows_t) else None)
        except ValueError as e:
            raise Malformed("sphere tracking", f"obstacles/spheres: {' '.join(str(e).split())}") from None
        self._key_ids.update(new)
        self._next_id = nxt
        if len(self._key_ids) > MAX_SPHERE_KEYS:  # a sender that renumbers every message: start afresh
            self.reset_world()
        self._spheres_t = t
        self._spheres = tracked
        del spheres
        self._release("obstacles/spheres")
        self._rebuild_obstacles()

    def _on_points(self, msg: PointCloud2) -> None:
        pts = points_from_cloud(msg, self.frame)
        stamp = stamp_or_none(msg.header.stamp)
        try:
            cloud = self._cn.PointCloud(pts) if len(pts) else None
        except ValueError as e:
            raise Malformed("cloud range", f"obstacles/points: {' '.join(str(e).split())}") from None
        t = self._now() if stamp is None else stamp
        dt = 0.0 if self._cloud_t is None else min(max(t - self._cloud_t, 0.0), 1e6)
        # motion from successive clouds (unknown: the tracker's speed bound), so that no cloud counts as static
        self._cloud = None if cloud is None else self.tracker.track_cloud(cloud, dt)
        self._cloud_t = t
        self._release("obstacles/points")
        self._rebuild_obstacles()

    def _on_camera_pose(self, index: int, msg: PoseStamped) -> None:
        self.camera.on_pose(index, msg, self.frame)

    def _on_depth(self, index: int, msg: Image) -> None:
        stamp = stamp_or_none(msg.header.stamp)
        self.camera.hold(index, msg, self._now() if stamp is None else stamp)
        self._release(f"{self.camera.cameras[index].name}/depth")
        self._fuse_cameras()

    def _fuse_cameras(self, _msg: Any = None) -> None:
        """Integrates the held depth images into the map once they make a set (:mod:`.camera`)."""
        if not self.camera.due():
            return
        cloud, refused = self.camera.fuse(np.asarray(self.ekf.state, dtype=np.float64))
        for topic, e in refused:
            self._drop(topic, e)
        if cloud is not None:
            self._camera_cloud = cloud if len(cloud) else None
            self._rebuild_obstacles()
        self._release("cameras")

    def _on_goal(self, msg: PointStamped) -> None:
        g, stamp = goal_from_point(msg, self.frame)
        t = self._now() if stamp is None else stamp
        try:
            self.set_goal(g)  # the core's range first: the arithmetic below then stays finite
        except ValueError as e:
            raise Malformed("goal range", " ".join(str(e).split())) from None  # the core's line names the goal
        # A goal that moves no faster than the tip may is a moving goal: feed its velocity
        # forward (as cn.simulate does for circle goals); a larger jump is a new goal.
        if self._goal_prev is not None:
            gp, tp = self._goal_prev
            dtg = t - tp
            if 0.0 < dtg <= 5.0 * self.dt and np.linalg.norm(g - gp) <= self.max_tip_speed * dtg:
                self.nav.goal_velocity = (g - gp) / dtg  # at most max_tip_speed
        self._goal_prev = (g, t)
        self._release("goal")

    def _on_watchdog(self, _msg: Any = None) -> None:
        if not self.active:  # not commanding: the command topics are someone else's
            return
        if self._last_tip is None or time.monotonic() - self._last_tip < self.watchdog_timeout:
            return
        if not self.stale:
            self.stale = True
            self.node.get_logger().warning(f"tip_sensors: none for {self.watchdog_timeout:g} s; zero rates until they resume")
        self.u_prev = self.zeros  # the actuators hold still: the next prediction must know
        self.mode = "hold"
        self.publish_zero()

    def _on_tips(self, msg: PoseArray) -> None:
        self._last_tip = time.monotonic()
        if self.stale:
            self.stale = False
            self.node.get_logger().info("tip_sensors: resumed")
        try:
            u, q = self.tick(msg)
        except Exception as e:  # noqa: BLE001 - an unexpected failure: answer zero, stay up
            self._fault("tip_sensors", e)
            u, q = self.zeros, self.q_last
        if self.active:
            self.pub_rates.publish(joint_state(self.names, q, u, msg.header.stamp))
            self.pub_array.publish(float64_array(u))
        if self.publish_every and self.ticks % self.publish_every == 0:
            self._guard("views", lambda m: self._publish_views(q, m))(msg)
        self._poll_cameras(None)  # after the answer: a set whose wait is over, when no camera image comes to close it

    def tick(self, msg: PoseArray) -> tuple[np.ndarray, np.ndarray]:
        """One control tick on a tip message -> (rates (3N,) [m/s], estimate (3N,) [m]), both
        finite, rates within the limits."""
        self.ticks += 1
        ok = True
        try:
            y = positions_from_pose_array(msg, self.n, self.frame)
        except Malformed as e:
            self._drop("tip_sensors", e)
            y, ok = self.nan_tips, False
        self.u_prev = np.asarray(self.u_prev, dtype=np.float64)
        q = np.asarray(self.ekf.step(self.u_prev, y), dtype=np.float64)
        u = self.zeros
        if not np.isfinite(q).all():
            self._drop("estimator", Malformed("estimate", "estimator: non-finite estimate"))
            q, ok = np.nan_to_num(q, nan=0.0, posinf=0.0, neginf=0.0), False
        if ok and not self.holds and not self.paused and self.active:
            try:
                u, self.info = self.supervisor.command(self.ekf, self.nav, self._obstacles)
                self.mode = str(self.info["mode"])
            except ValueError as e:  # a numerical failure of the command: hold still
                self._drop("navigator", Malformed("command", f"navigator: {e}"))
                u, self.mode = self.zeros, "hold"
            u = np.asarray(u, dtype=np.float64)
            if not np.isfinite(u).all():
                u = self.zeros
            u = np.clip(u, -self.rate_limits, self.rate_limits)
        else:
            self.mode = ("inactive" if not self.active else
                         "paused" if self.paused and ok and not self.holds else "hold")
        self.u_prev = u
        self.q_last = q
        return u, q

    def _publish_views(self, q: np.ndarray, msg: PoseArray) -> None:
        stamp = msg.header.stamp
        pts = np.asarray(self.robot.backbone(q, points_per_segment=10), dtype=np.float64)
        self.pub_backbone.publish(backbone_markers(pts, self.radii, stamp, self.frame, ns="backbone",
                                                   active=int(self.ekf.active_segments)))
        self.pub_shape.publish(segment_poses(np.asarray(self.robot.pose(q, self.sigmas)), stamp, self.frame))
        self.pub_status.publish(self.status(stamp))

    def status_values(self) -> dict[str, Any]:
        info = self.info
        contact = (info or {}).get("contact")
        health = self.ekf.health
        raised = [k for k, v in health["flags"].items() if v]
        return {
            "ready": bool(self.ekf.ready),
            "healthy": bool(health["healthy"]),
            "health_flags": ", ".join(raised) or "none",
            "reinits": int(health["reinits"]),
            "mode": self.mode,
            "active_segments": int(self.ekf.active_segments),
            "closest_clearance": float(contact["clearance"]) if contact else math.inf,
            "safety_filter_active": bool((info or {}).get("filtered", False)),
            "qp_infeasible": bool((info or {}).get("infeasible", False)),
            "rejected_readings": int(self.ekf.rejected),
            "malformed_messages": self.malformed,
            "internal_errors": self.faults,
            "holding": "; ".join(f"{k}: {v}" for k, v in sorted(self.holds.items())) or "no",
            "paused": self.paused,
            "active": self.active,
            "tips_stale": self.stale,
            "ticks": self.ticks,
            "method": self.nav.method,
        }

    def status(self, stamp: Any = None) -> DiagnosticArray:
        if stamp is None:
            stamp = stamp_from_seconds(max(self._now(), 0.0))
        v = self.status_values()
        if self.holds:
            level, text = DiagnosticStatus.ERROR, "holding: " + v["holding"]
        elif not self.active:
            level, text = DiagnosticStatus.WARN, "inactive (lifecycle): no commands, the estimator tracks the readings"
        elif self.stale:
            level, text = DiagnosticStatus.ERROR, "holding: tip_sensors stale (watchdog)"
        elif self.paused:
            level, text = DiagnosticStatus.WARN, "paused (zero rates)"
        elif not v["ready"]:
            level, text = DiagnosticStatus.WARN, f"estimating ({v['active_segments']}/{self.n} segments), safe mode: {v['mode']}"
        elif not v["healthy"]:
            level, text = DiagnosticStatus.ERROR, (f"estimator unhealthy ({v['health_flags']}), safe mode: {v['mode']} "
                                                   "(service reset_health clears the flags)")
        else:
            level, text = DiagnosticStatus.OK, "navigating"
        return diagnostics(v, stamp, level, text)


def _duration(seconds: float) -> Any:
    from rclpy.duration import Duration

    return Duration(nanoseconds=int(seconds * 1e9))
