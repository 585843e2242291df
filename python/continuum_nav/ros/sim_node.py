"""The simulated robot node ``continuum_nav_sim``: the scenario's plant, tip sensors, obstacles
and goals (:class:`~continuum_nav.ros.world.World`) on ROS 2, the other half of the closed loop
of Fig. 11.6 over DDS.

Per tick k (sim time ``t = k dt``; stamps are the start's wall-clock time plus t) it publishes
``goal`` (PointStamped; when it moves, and once a second), ``obstacles/spheres`` (MarkerArray, id = obstacle index) or
``obstacles/points`` (PointCloud2), every ``publish_every`` ticks ``backbone/true`` (the true
body), and last ``tip_sensors`` (PoseArray); then it waits for the ``tendon_rates`` answer that
carries this tick's stamp and integrates it over dt. An answer that has not come by the tick's
deadline is a missing command: zero rates for that tick. The deadline is the next tick's wall
time at ``rate`` times real time, or, with ``rate = 0`` (lockstep), ``answer_timeout`` after the
tip message: then the loop runs as fast as the pair can and every tick is answered.
"""

from __future__ import annotations

import gc
import math
import threading
import time
from collections import OrderedDict
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PointStamped, PoseArray
from rclpy.executors import Executor
from rclpy.node import Node
from sensor_msgs.msg import JointState, PointCloud2
from visualization_msgs.msg import MarkerArray

from .messages import (
    backbone_markers,
    cloud_from_points,
    joint_names,
    point_stamped,
    pose_array,
    sphere_markers,
    stamp_from_seconds,
)
from .world import World

__all__ = ["SimNode"]

QOS_DEPTH = 10
#: Milliseconds above which the sim's own work, a late wake-up or a GC pause is logged in the metrics.
STALL_MS = 5.0


class SimNode:
    """Publishers, the ``tendon_rates`` subscription and the tick loop on an rclpy ``node``."""

    def __init__(self, node: Node, world: World, frame_id: str = "world", publish_every: int = 5):
        self.node = node
        self.world = world
        self.frame = frame_id
        self.publish_every = int(publish_every)
        self.names = joint_names(world.n)
        self.radii = np.asarray(world.robot.radii, dtype=np.float64)
        self.pub_goal = node.create_publisher(PointStamped, "goal", QOS_DEPTH)
        if world.points_model:
            self.pub_obs = node.create_publisher(PointCloud2, "obstacles/points", QOS_DEPTH)
        else:
            self.pub_obs = node.create_publisher(MarkerArray, "obstacles/spheres", QOS_DEPTH)
        self.pub_truth = node.create_publisher(MarkerArray, "backbone/true", QOS_DEPTH)
        self.pub_tips = node.create_publisher(PoseArray, "tip_sensors", QOS_DEPTH)
        self.sub_rates = node.create_subscription(JointState, "tendon_rates", self._on_rates, QOS_DEPTH)
        node.create_subscription(DiagnosticArray, "status", self._on_status, QOS_DEPTH)
        self._pending: int | None = None
        self._t_pub = 0.0
        self._reply: tuple[np.ndarray, np.ndarray] | None = None
        self._answered = threading.Event()
        self.latencies: list[float] = []
        self.stale = 0
        #: stamp -> publish time of the recent ticks (an answer that comes late is still timed)
        self._sent: OrderedDict[int, float] = OrderedDict()
        self.late_latencies: list[float] = []
        #: (tick, how late its tip message went out after the tick's slot began [s]) per missed tick
        self.missed_ticks: list[tuple[int, float]] = []
        self.bad_replies = 0
        self._warned: set[str] = set()
        self.ready = False
        self.active_segments = 0
        self.q_est: list[np.ndarray] = []
        self.ready_log: list[tuple[bool, int]] = []

    # ---------------------------------------------------------------------------- callbacks

    def _warn_once(self, kind: str, text: str) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            self.node.get_logger().warning(text + " (logged once)")

    def _on_rates(self, msg: JointState) -> None:
        try:
            self._take_rates(msg)
        except Exception as e:  # noqa: BLE001 - a bad answer is a missing command, never a crash
            self.bad_replies += 1
            self._warn_once("reply error", f"tendon_rates: unusable answer ({type(e).__name__}: {e}); "
                                           "treated as a missing command")

    def _take_rates(self, msg: JointState) -> None:
        t_rx = time.perf_counter()
        s = msg.header.stamp
        key = s.sec * 1_000_000_000 + s.nanosec
        if self._pending is None or key != self._pending:
            self.stale += 1  # an answer to an older tick (it came too late) or to someone else
            if key in self._sent:
                self.late_latencies.append(t_rx - self._sent.pop(key))
            return
        n3 = 3 * self.world.n
        # Copies: a view of the message's array.array keeps a memoryview, a buffer and the
        # array alive per kept estimate, three objects the garbage collector then scans on every
        # full collection (60-80 ms pauses of the sim after 20000-40000 ticks, docs/ros.md).
        u = np.array(msg.velocity, dtype=np.float64)
        q = np.array(msg.position, dtype=np.float64)
        if len(u) != n3 or (len(msg.name) and list(msg.name) != self.names):
            self.bad_replies += 1
            self._warn_once("reply", f"tendon_rates: expected {n3} rates named seg{{i}}_tendon{{j}}, got {len(u)} "
                                     f"({list(msg.name)[:3]}...); treated as a missing command")
            return
        if not np.isfinite(u).all():
            self.bad_replies += 1
            self._warn_once("reply nan", "tendon_rates: a non-finite rate; treated as a missing command")
            return
        self._sent.pop(key, None)
        self._reply = (u, q if len(q) == n3 else np.full(n3, np.nan))
        self.latencies.append(t_rx - self._t_pub)
        self._pending = None
        self._answered.set()

    def _on_status(self, msg: DiagnosticArray) -> None:
        # Only the navigator's status, and only values that read as what they should be: a
        # status from another node (or a garbled one) changes nothing here.
        for st in msg.status:
            if st.name != "continuum_nav: navigator":
                continue
            for kv in st.values:
                if kv.key == "ready" and kv.value in ("true", "false"):
                    self.ready = kv.value == "true"
                elif kv.key == "active_segments":
                    v = kv.value.strip()
                    if v.isascii() and v.isdigit() and int(v) <= self.world.n:
                        self.active_segments = int(v)
                    else:
                        self._warn_once("status", f"status: active_segments {kv.value[:40]!r} is not a segment "
                                                  f"count 0..{self.world.n}; ignored")

    # --------------------------------------------------------------------------------- loop

    def wait_for_navigator(self, executor: Executor, timeout: float) -> bool:
        """Spins until a navigator subscribes to what this node publishes and publishes
        ``tendon_rates`` (at most ``timeout`` s); True when it did."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if (self.pub_tips.get_subscription_count() and self.pub_obs.get_subscription_count()
                    and self.pub_goal.get_subscription_count() and self.sub_rates.get_publisher_count()):
                # Both directions are matched once each side has seen the other's endpoints;
                # give the navigator's side a moment to match ours as well.
                settle = time.monotonic() + 0.3
                while time.monotonic() < settle:
                    executor.spin_once(timeout_sec=0.05)
                return True
            executor.spin_once(timeout_sec=0.05)
        return False

    def run(self, executor: Executor, ticks: int, rate: float = 1.0,
            answer_timeout: float = 0.5, threaded: bool = False) -> dict[str, Any]:
        """Runs ``ticks`` ticks (fewer when the scenario stops at its goal) and returns the
        metrics: the world's (docs/design.md, on the true state) plus the loop's timing.

        ``threaded``: the executor spins in a thread of its own and the tick loop waits for the
        answer on an event (else the loop spins the executor itself until the deadline)."""
        if threaded:
            from rclpy.task import Future

            done = Future()
            spinner = threading.Thread(target=executor.spin_until_future_complete, args=(done,),
                                       kwargs={"timeout_sec": None}, name="continuum_nav_sim executor", daemon=True)
            spinner.start()
            try:
                return self._run(executor, ticks, rate, answer_timeout, threaded)
            finally:
                done.set_result(True)
                executor.wake()
                spinner.join(timeout=5.0)
        return self._run(executor, ticks, rate, answer_timeout, threaded)

    def _run(self, executor: Executor, ticks: int, rate: float, answer_timeout: float,
             threaded: bool) -> dict[str, Any]:
        w = self.world
        dt = w.dt
        base = time.time()
        n3 = 3 * w.n
        refresh = max(1, int(round(1.0 / dt)))
        last_goal: np.ndarray | None = None
        stalls: list[dict[str, Any]] = []  # ticks where the sim itself took > STALL_MS
        gc_pauses: list[dict[str, Any]] = []
        gc_t = [0.0]

        def on_gc(phase: str, info: dict[str, Any]) -> None:  # the collector's pauses, timed
            if phase == "start":
                gc_t[0] = time.perf_counter()
            elif (ms := (time.perf_counter() - gc_t[0]) * 1e3) > STALL_MS:
                gc_pauses.append({"tick": w.k, "generation": info["generation"], "ms": ms})

        # Everything made so far (modules, rclpy, the world) lives for the run: out of the
        # collector's scans, so that a full collection in the loop is short.
        gc.collect()
        gc.freeze()
        gc.callbacks.append(on_gc)
        t0 = time.perf_counter()
        t_free = t0  # when the previous tick's wait ended
        for k in range(ticks):
            y, seen, goal, _ = w.observe()
            stamp = stamp_from_seconds(base + w.t)
            # The goal when it moves (and once a second for late joiners): a static goal would
            # otherwise cost the navigator one more callback per tick.
            if last_goal is None or not np.array_equal(goal, last_goal) or k % refresh == 0:
                self.pub_goal.publish(point_stamped(goal, stamp, self.frame))
                last_goal = goal
            if w.points_model:
                self.pub_obs.publish(cloud_from_points(seen, stamp, self.frame))
            else:
                self.pub_obs.publish(sphere_markers(seen, stamp, self.frame, ns="obstacles",
                                                    ids=self._sphere_ids(seen)))
            if self.publish_every and k % self.publish_every == 0:
                pts = np.asarray(w.robot.backbone(w.q, points_per_segment=10), dtype=np.float64)
                self.pub_truth.publish(backbone_markers(pts, self.radii, stamp, self.frame, ns="backbone_true", alpha=0.5))
            self._reply = None
            self._answered.clear()
            self._pending = stamp.sec * 1_000_000_000 + stamp.nanosec
            self._t_pub = time.perf_counter()
            if (work := self._t_pub - t_free) > STALL_MS * 1e-3:  # apply, observe and publish took long
                stalls.append({"tick": k, "work_ms": work * 1e3})
            self._sent[self._pending] = self._t_pub
            if len(self._sent) > 200:  # bounded: answers older than 200 ticks are not timed
                self._sent.popitem(last=False)
            self.pub_tips.publish(pose_array(y, stamp, self.frame))
            deadline = self._t_pub + answer_timeout if rate <= 0 else t0 + (k + 1) * dt / rate
            while True:
                left = deadline - time.perf_counter()
                if left <= 0 or (rate <= 0 and self._reply is not None):
                    break
                if threaded:
                    if self._answered.wait(timeout=left) and rate > 0:
                        time.sleep(max(deadline - time.perf_counter(), 0.0))  # keep the tick's slot
                        break
                else:
                    executor.spin_once(timeout_sec=left)
            self._pending = None
            t_free = time.perf_counter()
            if rate > 0 and (late := t_free - deadline) > STALL_MS * 1e-3:  # the wait returned late
                stalls.append({"tick": k, "wait_overrun_ms": late * 1e3})
            reply = self._reply
            if reply is None:  # lockstep: no slot, the message went out when the tick began
                self.missed_ticks.append((k, self._t_pub - (t0 + k * dt / rate) if rate > 0 else 0.0))
            self.q_est.append(reply[1] if reply is not None else np.full(n3, np.nan))
            self.ready_log.append((self.ready, self.active_segments))
            w.apply(None if reply is None else reply[0])
            if w.finished:
                break
        wall = time.perf_counter() - t0
        gc.callbacks.remove(on_gc)
        gc.unfreeze()
        m = w.metrics()
        lat = np.asarray(self.latencies) * 1e3
        m.update({
            "method": w.d["navigator"]["method"],
            "transport": "ros2",
            "rate": rate,
            "wall_time": wall,
            "tick_rate_hz": w.k / wall if wall > 0 else math.nan,
            "real_time_factor": w.k * dt / wall if wall > 0 else math.nan,
            "answered": int(len(lat)),
            "stale_replies": self.stale,
            "start_unix": base,  # wall-clock time [s] of tick 0's slot: tick k's slot begins k dt / rate later
            # why commands were missed: each missed tick, how late its tip message went out after
            # its slot began (the sim's own delay), and the latency of the answers that came late
            "missed_ticks": [{"tick": k, "published_late_ms": d * 1e3} for k, d in self.missed_ticks],
            "late_answer_latency_ms": [v * 1e3 for v in self.late_latencies],
            # where the sim's own loop was slow (> STALL_MS): its work between two waits, a wait
            # that returned late, the garbage collector's pauses
            "sim_stalls": stalls,
            "gc_pauses": gc_pauses,
            "bad_replies": self.bad_replies,
            "latency_ms": {
                "n": int(len(lat)),
                "median": float(np.median(lat)) if len(lat) else None,
                "p99": float(np.percentile(lat, 99)) if len(lat) else None,
                "max": float(lat.max()) if len(lat) else None,
            },
        })
        return m

    def _sphere_ids(self, seen: np.ndarray) -> list[int]:
        # Marker id = index of the scenario obstacle (a stable identity for velocity tracking):
        # a sensed sphere is the true one of the same radius closest to it.
        truth = self.world._obs
        if truth is None or len(seen) == 0:
            return []
        d = np.linalg.norm(seen[:, None, :3] - truth[None, :, :3], axis=2) + 1e3 * np.abs(seen[:, None, 3] - truth[None, :, 3])
        return [int(i) for i in d.argmin(axis=1)]

    # ------------------------------------------------------------------------------ outputs

    def result(self) -> Any:
        """The run as a :class:`continuum_nav.result.RecordedResult` (for :func:`continuum_nav.mcaplog.write_mcap`):
        the true arrays of the world and the estimate the navigator sent with each answer (NaN
        for unanswered ticks)."""
        from ..result import RecordedResult

        w = self.world
        r = w.result()
        t = int(r.n_ticks)
        n3 = 3 * w.n
        q_est = np.asarray(self.q_est[:t], dtype=np.float64).reshape(t, n3)
        filled = np.where(np.isfinite(q_est), q_est, 0.0)
        tips_est = np.asarray(w.robot.tips(filled)).reshape(t, w.n, 3)
        ready = np.array([rd for rd, _ in self.ready_log[:t]], dtype=bool)
        active = np.array([a for _, a in self.ready_log[:t]], dtype=np.uint32)
        return RecordedResult(
            t=r.t, q_true=r.q_true, q_est=filled, commands=r.commands, measurements=r.measurements,
            tips_true=r.tips_true, tips_est=tips_est, goals=r.goals, spheres=r.spheres, clearance=r.clearance,
            tip_error=r.tip_error, ready=ready, active_segments=active, metrics=w.metrics(),
            scenario=w.scenario, method=str(w.d["navigator"]["method"]), seed=w.seed)
