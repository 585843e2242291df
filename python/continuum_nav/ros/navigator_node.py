"""The live navigator node ``continuum_nav``: tip readings in, tendon rates out, one control tick
per ``tip_sensors`` message.

Topics (relative names: a namespace or remapping places them):

==========================  ====  ===================================  ==============================================
topic                       dir   type                                 content
==========================  ====  ===================================  ==============================================
``tip_sensors``             in    geometry_msgs/msg/PoseArray          N segment-tip readings [m], base to end, frame
                                                                       ``world``; a NaN position = missing reading
``obstacles/spheres``       in    visualization_msgs/msg/MarkerArray   SPHERE markers: pose.position = centre,
                                                                       scale.x = diameter, (ns, id) = identity
``obstacles/points``        in    sensor_msgs/msg/PointCloud2          float32 x, y, z: sampled obstacle surfaces
``goal``                    in    geometry_msgs/msg/PointStamped       tip goal [m]
``tendon_rates``            out   sensor_msgs/msg/JointState           ``seg{i}_tendon{j}``: velocity = rates [m/s],
                                                                       position = estimated deviations [m]; stamp of
                                                                       the tip message answered
``backbone``                out   visualization_msgs/msg/MarkerArray   estimated body, one LINE_STRIP per segment
``status``                  out   diagnostic_msgs/msg/DiagnosticArray  ready, health flags, mode, clearance, filter...
==========================  ====  ===================================  ==============================================

A tick: one ``MultistageEKF.step`` (with the rates sent in the previous answer, which the plant
applied over the tick), then, while the estimate is trusted (ready and no health flag), one
``Navigator.command_info`` on the latest obstacles and goal; otherwise the navigator's safe mode
(``Navigator.safe_command_info``, docs/safety.md "Safe mode") on the dead-reckoned state: hold
while nothing is near, back away from what approaches. Sphere markers go through the core's
``SphereTracker`` (velocities, and memory of spheres that drop out of a message for the
scenario's ``[tracker]`` time, with a growing margin). The answer never holds a NaN or a rate beyond ``Robot.rate_limits``.
A malformed message (wrong count, every reading NaN, wrong frame, a bad marker or cloud) is logged
once per kind; a malformed tip message is answered with zero rates (the estimator still predicts
with the last rates), and a malformed obstacle or goal message holds the robot (zero rates) until
that topic sends a valid one again: the node never moves on a world it could not read.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PointStamped, PoseArray
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from visualization_msgs.msg import MarkerArray

from .messages import (
    Malformed,
    backbone_markers,
    diagnostics,
    goal_from_point,
    joint_names,
    joint_state,
    points_from_cloud,
    positions_from_pose_array,
    spheres_from_markers,
)

__all__ = ["NavigatorNode", "build_estimator", "build_navigator"]

QOS_DEPTH = 10


def build_estimator(scenario: Any) -> Any:
    """The scenario's multistage EKF (as ``cn.simulate`` builds it from ``[estimator]``)."""
    import continuum_nav as cn

    d = scenario.to_dict()
    e, s = d["estimator"], d["sensor"]
    q_est = (d.get("initial") or {}).get("q_estimate") or None
    return cn.MultistageEKF(
        scenario.robot(), dt=scenario.dt, process_noise=e["process_noise"],
        measurement_noise=e.get("measurement_noise") or s["noise"] ** 2, threshold=e["threshold"],
        initial_covariance=e["initial_covariance"], init_state=e["init_state"], outlier_gate=e["outlier_gate"],
        error_smoothing=e["error_smoothing"], all_segments=e["all_segments"], x0=q_est, health=e.get("health"))


def _default_method() -> str:
    import continuum_nav as cn

    return cn.Scenario.from_dict({"goals": [{"position": [0.0, 0.0, 0.3]}]}).method


def build_navigator(scenario: Any, goal: Any) -> Any:
    """The scenario's navigator: ``cn.Navigator(robot, goal=..., **[navigator])``, the project's
    default navigator unless the scenario names another method."""
    import continuum_nav as cn

    gains = dict(scenario.to_dict()["navigator"])
    method = gains.pop("method")
    kwargs: dict[str, Any] = {"goal": goal, "dt": scenario.dt, **gains}
    if method != _default_method():
        kwargs["method"] = method
    return cn.Navigator(scenario.robot(), **kwargs)


def _first_goal(scenario: Any) -> np.ndarray:
    from ..world import GoalSequence

    return GoalSequence(scenario.to_dict()["goals"]).target(0.0)[0]


class NavigatorNode:
    """The navigator's subscriptions, publishers and per-tick logic on an rclpy ``node``.

    Args:
        node: the rclpy node (named ``continuum_nav`` by the CLI).
        scenario: robot, estimator and navigator settings; its first goal is the goal until a
            ``goal`` message arrives.
        frame_id: the frame every input must be in.
        publish_every: ``backbone`` and ``status`` every this many ticks (0: never).
    """

    def __init__(self, node: Node, scenario: Any, frame_id: str = "world", publish_every: int = 5):
        import continuum_nav as cn

        self._cn = cn
        self.node = node
        self.scenario = scenario
        self.robot = scenario.robot()
        self.n = self.robot.n_segments
        self.dt = float(scenario.dt)
        self.frame = frame_id
        self.publish_every = int(publish_every)
        self.ekf = build_estimator(scenario)
        self.nav = build_navigator(scenario, _first_goal(scenario))
        self.max_tip_speed = float(self.nav.gains["max_tip_speed"])
        self.rate_limits = np.asarray(self.robot.rate_limits, dtype=np.float64)
        self.radii = np.asarray(self.robot.radii, dtype=np.float64)
        self.names = joint_names(self.n)
        self.zeros = np.zeros(3 * self.n)
        self.nan_tips = np.full((self.n, 3), np.nan)
        self.u_prev = self.zeros.copy()
        self.ticks = 0
        self.malformed = 0
        self.holds: dict[str, str] = {}
        self.info: dict[str, Any] | None = None
        self._warned: set[tuple[str, str]] = set()
        self._tracker = cn.SphereTracker(**(scenario.to_dict().get("tracker") or {}))
        self._key_ids: dict[tuple[str, int], int] = {}
        self._spheres_t: float | None = None
        self.q_dr = np.asarray(self.ekf.state, dtype=np.float64).copy()
        self.limits = np.asarray(self.robot.tendon_limits, dtype=np.float64)
        self.mode = "hold"
        self._spheres: Any = None
        self._cloud: Any = None
        self._obstacles: Any = None
        self._goal_prev: tuple[np.ndarray, float] | None = None
        # Obstacle and goal subscriptions first: when a tick's messages are ready together the
        # executor serves them in creation order, so the tick uses this tick's obstacles.
        node.create_subscription(MarkerArray, "obstacles/spheres", self._on_spheres, QOS_DEPTH)
        node.create_subscription(PointCloud2, "obstacles/points", self._on_points, QOS_DEPTH)
        node.create_subscription(PointStamped, "goal", self._on_goal, QOS_DEPTH)
        node.create_subscription(PoseArray, "tip_sensors", self._on_tips, QOS_DEPTH)
        self.pub_rates = node.create_publisher(JointState, "tendon_rates", QOS_DEPTH)
        self.pub_backbone = node.create_publisher(MarkerArray, "backbone", QOS_DEPTH)
        self.pub_status = node.create_publisher(DiagnosticArray, "status", QOS_DEPTH)

    # ------------------------------------------------------------------------------ helpers

    def _warn_once(self, topic: str, e: Malformed) -> None:
        self.malformed += 1
        if (topic, e.kind) not in self._warned:
            self._warned.add((topic, e.kind))
            self.node.get_logger().warning(f"{e} (logged once per kind; answered with zero rates)")

    def _hold(self, topic: str, e: Malformed) -> None:
        self.holds[topic] = str(e)
        self._warn_once(topic, e)

    def _release(self, topic: str) -> None:
        if self.holds.pop(topic, None) is not None:
            self.node.get_logger().info(f"{topic}: valid again")

    def _rebuild_obstacles(self) -> None:
        parts = [o for o in (self._spheres, self._cloud) if o is not None]
        self._obstacles = None if not parts else parts[0] if len(parts) == 1 else parts

    def _now(self) -> float:
        return self.node.get_clock().now().nanoseconds * 1e-9

    # ---------------------------------------------------------------------------- callbacks

    def _on_spheres(self, msg: MarkerArray) -> None:
        try:
            keys, rows, stamp = spheres_from_markers(msg, self.frame)
        except Malformed as e:
            self._spheres = None
            self._rebuild_obstacles()
            self._hold("obstacles/spheres", e)
            return
        self._release("obstacles/spheres")
        t = self._now() if stamp is None else stamp
        dt = 0.0 if self._spheres_t is None else max(t - self._spheres_t, 0.0)
        self._spheres_t = t
        ids = [self._key_ids.setdefault(k, len(self._key_ids)) for k in keys]
        rows, vel, _ages = self._tracker.update(np.asarray(rows, dtype=np.float64).reshape(-1, 4), dt, keys=ids)
        self._spheres = self._cn.Spheres(rows, velocities=vel) if len(rows) else None
        self._rebuild_obstacles()

    def _on_points(self, msg: PointCloud2) -> None:
        try:
            pts = points_from_cloud(msg, self.frame)
        except Malformed as e:
            self._cloud = None
            self._rebuild_obstacles()
            self._hold("obstacles/points", e)
            return
        self._release("obstacles/points")
        self._cloud = self._cn.PointCloud(pts) if len(pts) else None
        self._rebuild_obstacles()

    def _on_goal(self, msg: PointStamped) -> None:
        try:
            g, stamp = goal_from_point(msg, self.frame)
        except Malformed as e:
            self._hold("goal", e)
            return
        self._release("goal")
        t = self._now() if stamp is None else stamp
        v = np.zeros(3)
        # A goal that moves no faster than the tip may is a moving goal: feed its velocity
        # forward (as cn.simulate does for circle goals); a larger jump is a new goal.
        if self._goal_prev is not None:
            gp, tp = self._goal_prev
            dtg = t - tp
            if 0.0 < dtg <= 5.0 * self.dt and np.linalg.norm(g - gp) <= self.max_tip_speed * dtg:
                v = (g - gp) / dtg
        self._goal_prev = (g, t)
        self.nav.goal = g
        self.nav.goal_velocity = v

    def _on_tips(self, msg: PoseArray) -> None:
        u, q = self.tick(msg)
        self.pub_rates.publish(joint_state(self.names, q, u, msg.header.stamp))
        if self.publish_every and self.ticks % self.publish_every == 0:
            self._publish_views(q, msg)

    def tick(self, msg: PoseArray) -> tuple[np.ndarray, np.ndarray]:
        """One control tick on a tip message -> (rates (3N,) [m/s], estimate (3N,) [m]), both
        finite, rates within the limits."""
        self.ticks += 1
        ok = True
        try:
            y = positions_from_pose_array(msg, self.n, self.frame)
        except Malformed as e:
            self._warn_once("tip_sensors", e)
            y, ok = self.nan_tips, False
        q = np.asarray(self.ekf.step(self.u_prev, y), dtype=np.float64)
        u = self.zeros
        if not np.isfinite(q).all():
            self._warn_once("estimator", Malformed("estimate", "estimator: non-finite estimate"))
            q, ok = np.nan_to_num(q, nan=0.0, posinf=0.0, neginf=0.0), False
        if ok and not self.holds:
            trusted = bool(self.ekf.trusted)
            try:
                if trusted:
                    self.q_dr = q.copy()
                    u, self.info = self.nav.command_info(q, self._obstacles)
                else:
                    u, self.info = self.nav.safe_command_info(self.q_dr, self._obstacles)
                self.mode = str(self.info["mode"])
            except ValueError as e:  # a numerical failure of the command: hold still
                self._warn_once("navigator", Malformed("command", f"navigator: {e}"))
                u, self.mode = self.zeros, "hold"
            if not np.isfinite(u).all():
                u = self.zeros
            u = np.clip(u, -self.rate_limits, self.rate_limits)
        else:
            self.mode = "hold"
        if self.mode != "navigate":
            # Dead reckoning while the estimate is not trusted: integrate what was commanded.
            self.q_dr = np.clip(self.q_dr + self.dt * u, self.limits[:, 0], self.limits[:, 1])
        self.u_prev = u
        return u, q

    def _publish_views(self, q: np.ndarray, msg: PoseArray) -> None:
        stamp = msg.header.stamp
        pts = np.asarray(self.robot.backbone(q, points_per_segment=10), dtype=np.float64)
        self.pub_backbone.publish(backbone_markers(pts, self.radii, stamp, self.frame, ns="backbone",
                                                   active=int(self.ekf.active_segments)))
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
            "holding": "; ".join(f"{k}: {v}" for k, v in sorted(self.holds.items())) or "no",
            "ticks": self.ticks,
            "method": self.nav.method,
        }

    def status(self, stamp: Any) -> DiagnosticArray:
        v = self.status_values()
        if self.holds:
            level, text = DiagnosticStatus.ERROR, "holding: malformed input"
        elif not v["ready"]:
            level, text = DiagnosticStatus.WARN, f"estimating ({v['active_segments']}/{self.n} segments), safe mode: {v['mode']}"
        elif not v["healthy"]:
            level, text = DiagnosticStatus.ERROR, f"estimator unhealthy ({v['health_flags']}), safe mode: {v['mode']}"
        else:
            level, text = DiagnosticStatus.OK, "navigating"
        return diagnostics(v, stamp, level, text)
