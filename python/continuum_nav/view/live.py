"""The live closed loop of the 3D view: plant -> tip sensors -> multistage EKF -> navigator.

Per tick the loop makes a handful of Rust calls (``Robot.position`` for the true body,
``MultistageEKF.step``, ``Navigator.command_info`` on the estimate and once more on the true
state for the true clearance); the sensor noise is drawn with numpy for a whole chunk of ticks
at once, and the plant ``q += dt * u`` (clamped to the tendon limits, as in the core's
constant-curvature plant) is one vector operation. The view asks for ticks in chunks
(:meth:`LiveLoop.advance`), so nothing here runs per drawn point.

The obstacle motion of the scenario (waypoints, sinusoids) and a moving (circle) goal are
tabulated by one ``cn.simulate`` call (method "none", so it is quick) over
:data:`TRACK_SECONDS`; past its end they hold their last position. The navigator's feed-forward
goal velocity is the central difference of that table. An obstacle the user dragged stays where
it was dropped; so does a dragged goal (until :meth:`LiveLoop.follow_scenario_goal`). Goal
sequences are not advanced live: the goal stays on the first one unless the user picks another.

Slow path, documented: the obstacle sensor (range limit, surface sampling for the point model,
velocity differencing of the spheres, like the core's ``ObstacleSensor`` and ``SphereTracker``)
is a few numpy operations per tick, since no Rust binding exposes it on its own.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from .frame import Frame, History
from .geometry import fibonacci_sphere, segment_of

__all__ = ["LiveLoop", "NAV_GAINS", "TRACK_SECONDS"]

#: Seconds of scenario obstacle motion tabulated at start (at least the scenario's duration).
TRACK_SECONDS = 60.0
#: Smoothing of the differenced sphere velocities (the core's SphereTracker constant).
_VEL_SMOOTHING = 0.7
#: Navigator keys the panel offers as sliders (all numeric [navigator] keys).
NAV_GAINS = ("gain", "max_tip_speed", "c", "rb", "eta", "rho0", "max_repulsive_speed",
             "damping", "barrier_distance", "barrier_margin", "barrier_rate")


def _tracks(cn: Any, scenario: Any, d: dict[str, Any]) -> tuple[np.ndarray, np.ndarray | None]:
    """Ground truth per tick from the core (one simulate call, only when something moves):
    spheres (T, K, 4) and, when a goal moves (circle goals), the goal (T, 3), else None."""
    obs = d.get("obstacles") or []
    moving = any(o.get("waypoints") or o.get("sinusoid") for o in obs)
    circling = any(g.get("circle") is not None for g in (d.get("goals") or []))
    if not moving and not circling:
        row = np.array([[*o["center"], o["radius"]] for o in obs], dtype=np.float64).reshape(len(obs), 4)
        return row[None], None
    track = dict(d)
    track["duration"] = max(float(d.get("duration", 0.0)), TRACK_SECONDS)
    track["stop_at_goal"] = False
    if "plant" in track:  # the fast plant: only the tables are wanted
        track["plant"] = {**track["plant"], "model": "constant-curvature"}
    res = cn.simulate(cn.Scenario.from_dict(track), method="none")
    spheres = np.asarray(res.spheres, dtype=np.float64)
    if spheres.shape[1] == 0:
        spheres = np.zeros((1, 0, 4))
    return spheres, (np.asarray(res.goals, dtype=np.float64) if circling else None)


class LiveLoop:
    """A scenario's closed loop, stepped in chunks, with everything the panel may change.

    All public methods are thread-safe (the viewer's callbacks run in other threads).

    Args:
        scenario: a :class:`continuum_nav.Scenario`.
        method: "guarded", "electric", "magnetic" or "none"; default: the scenario's.
        seed: seed of the (numpy) sensor noise; default: the scenario's.
    """

    def __init__(self, scenario: Any, method: str | None = None, seed: int | None = None):
        import continuum_nav as cn

        self._cn = cn
        self.lock = threading.RLock()
        self.scenario = scenario
        d = scenario.to_dict()
        self._d = d
        self.robot = scenario.robot()
        self.dt = float(scenario.dt)
        self.tolerance = float(scenario.goal_tolerance)
        self.n = self.robot.n_segments
        self.n3 = self.robot.n_tendons
        self.seed = int(scenario.seed if seed is None else seed)
        self.method = str(method or (d.get("navigator") or {}).get("method", "magnetic"))
        nav = dict(d.get("navigator") or {})
        nav.pop("method", None)
        self.gains: dict[str, Any] = nav
        s = d.get("sensor") or {}
        self.sensor = {
            "noise": float(s.get("noise", 1e-3)),
            "dropout": float(s.get("dropout", 0.0)),
            "outlier_rate": float(s.get("outlier_rate", 0.0)),
            "outlier_scale": float(s.get("outlier_scale", 0.02)),
            "obstacle_range": float(s.get("obstacle_range", 0.08)),
            "obstacle_noise": float(s.get("obstacle_noise", 0.0)),
        }
        self.point_model = s.get("obstacle_model", "spheres") == "points"
        self._unit = fibonacci_sphere(int(s.get("points_per_obstacle", 64)))
        e = d.get("estimator") or {}
        self.estimator = {
            "process_noise": float(e.get("process_noise", 1e-10)),
            # the core's default R: the sensor noise squared
            "measurement_noise": float(e.get("measurement_noise") or self.sensor["noise"] ** 2),
            "threshold": float(e.get("threshold", 2e-3)),
        }
        self._ekf_fixed = {k: e[k] for k in ("initial_covariance", "init_state", "outlier_gate",
                                              "error_smoothing", "all_segments") if k in e}
        init = d.get("initial") or {}
        self._q0 = np.asarray(init.get("q") or np.zeros(self.n3), dtype=np.float64)
        self._x0 = np.asarray(init.get("q_estimate") or np.zeros(self.n3), dtype=np.float64)
        self.goals = [np.asarray(g["position"] if g.get("position") is not None else g["circle"]["center"], dtype=np.float64)
                      for g in (d.get("goals") or [])]
        self.goal = self.goals[0].copy() if self.goals else np.asarray(self.robot.tips(np.zeros(self.n3))[-1])
        self._track, self._goal_track = _tracks(cn, scenario, d)
        self._goal_vel = (np.gradient(self._goal_track, self.dt, axis=0)
                          if self._goal_track is not None and self._goal_track.shape[0] > 1 else None)
        self.goal_scripted = self._goal_track is not None
        if self._goal_track is not None:
            self.goal = self._goal_track[0].copy()
        self.n_obstacles = self._track.shape[1]
        self.obstacle_radii = self._track[0, :, 3].copy() if self.n_obstacles else np.zeros(0)
        self._override: dict[int, np.ndarray] = {}
        self._sig = np.asarray(self.robot.backbone_sigmas(10), dtype=np.float64)
        self._tip_idx = np.array([int(np.argmin(np.abs(self._sig - (i + 1)))) for i in range(self.n)])
        self._sig_r = np.asarray(self.robot.radii)[segment_of(self._sig, self.n)]
        lim = np.asarray(self.robot.tendon_limits, dtype=np.float64)
        self._lo, self._hi = lim[:, 0], lim[:, 1]
        self._probe = cn.Navigator(self.robot, "magnetic", goal=self.goal, dt=self.dt)
        self.history = History(self.n3)
        self._nav = self._make_nav(self.method, self.gains)
        self.reset()

    # ---------------------------------------------------------------- construction helpers

    def _make_nav(self, method: str, gains: dict[str, Any]) -> Any:
        return self._cn.Navigator(self.robot, method, goal=self.goal, dt=self.dt, **gains)

    def _make_ekf(self) -> Any:
        e = self.estimator
        return self._cn.MultistageEKF(self.robot, dt=self.dt, process_noise=e["process_noise"],
                                      measurement_noise=e["measurement_noise"], threshold=e["threshold"],
                                      x0=self._x0, **self._ekf_fixed)

    # ---------------------------------------------------------------- controls

    def reset(self) -> None:
        """Back to the scenario's start: initial state, a new estimator (with the current estimator
        settings), the noise seed, time 0. Goal, obstacle placements and gains are kept."""
        with self.lock:
            self.ekf = self._make_ekf()
            self.q = self._q0.copy()
            self.q_hat = np.asarray(self.ekf.state, dtype=np.float64)
            self.u = np.zeros(self.n3)
            self.tick = 0
            self.rng = np.random.default_rng(self.seed)
            self._prev_c: np.ndarray | None = None
            # Dead reckoning for safe mode starts from the initial estimate (as cn.simulate).
            self._q_dr: np.ndarray | None = self.q_hat.copy()
            self._vel = np.zeros((self.n_obstacles, 3))
            self.history.clear()
            self.readings = np.full((self.n, 3), np.nan)
            self.cloud = np.zeros((0, 3))
            self.info: dict[str, Any] | None = None
            self.clearance = self._true_clearance(self.q, self.spheres_at(0))
            if self.goal_scripted and self._goal_track is not None:
                self.goal = self._goal_track[0].copy()
            self.tip_error = float(np.linalg.norm(np.asarray(self.robot.tips(self.q))[-1] - self.goal))

    def set_method(self, method: str) -> None:
        """Switch the repulsion method ("electric", "magnetic", "none"); ValueError if unknown."""
        with self.lock:
            nav = self._make_nav(method, self.gains)
            self._nav, self.method = nav, method

    def set_gain(self, key: str, value: float) -> None:
        """Change one [navigator] key; the navigator is rebuilt at once (it has no state). Raises
        ValueError (naming the key) and keeps the old navigator when the core rejects the value."""
        with self.lock:
            gains = {**self.gains, key: value}
            nav = self._make_nav(self.method, gains)
            self._nav, self.gains = nav, gains

    def set_estimator(self, key: str, value: float) -> None:
        """Change process_noise [m^2], measurement_noise [m^2] or threshold [m]; takes effect at the
        next :meth:`reset` (a new filter restarts the multistage convergence). Validated now."""
        with self.lock:
            if key not in self.estimator:
                raise ValueError(f"estimator: unknown key {key!r}; expected one of {', '.join(self.estimator)}")
            old = self.estimator[key]
            self.estimator[key] = float(value)
            try:
                self._make_ekf()
            except ValueError:
                self.estimator[key] = old
                raise

    def set_sensor(self, key: str, value: float) -> None:
        """Change a tip-sensor setting (noise [m], dropout, outlier_rate, outlier_scale [m]) or the
        obstacle sensor's obstacle_range / obstacle_noise [m]; takes effect from the next tick."""
        with self.lock:
            if key not in self.sensor:
                raise ValueError(f"sensor: unknown key {key!r}; expected one of {', '.join(self.sensor)}")
            v = float(value)
            if not np.isfinite(v) or v < 0 or (key in ("dropout", "outlier_rate") and v > 1):
                raise ValueError(f"sensor.{key}: expected a non-negative number{' <= 1' if key in ('dropout', 'outlier_rate') else ''}, got {value!r}")
            self.sensor[key] = v

    def set_goal(self, position: Any) -> None:
        """Move the goal (3,) [m]; the navigator follows from the next tick."""
        g = np.asarray(position, dtype=np.float64).reshape(3)
        with self.lock:
            self.goal_scripted = False
            self._nav.goal = g
            self._nav.goal_velocity = np.zeros(3)
            self.goal = g.copy()

    def follow_scenario_goal(self) -> None:
        """Let the goal follow the scenario's moving goal again (no-op without one)."""
        with self.lock:
            self.goal_scripted = self._goal_track is not None

    def place_obstacle(self, k: int, center: Any) -> None:
        """Put obstacle k at ``center`` (3,) [m]; it stays there (its scripted motion stops)."""
        with self.lock:
            if not 0 <= k < self.n_obstacles:
                raise ValueError(f"obstacle: expected an index below {self.n_obstacles}, got {k}")
            self._override[k] = np.asarray(center, dtype=np.float64).reshape(3).copy()

    def restore_obstacles(self) -> None:
        """Give every obstacle back its scripted motion."""
        with self.lock:
            self._override.clear()

    # ---------------------------------------------------------------- the loop

    def spheres_at(self, tick: int) -> np.ndarray:
        """(K, 4) true spheres at ``tick`` (scripted track or the user's placement)."""
        s = self._track[min(tick, self._track.shape[0] - 1)].copy()
        for k, c in self._override.items():
            s[k, :3] = c
        return s

    def _true_clearance(self, q: np.ndarray, spheres: np.ndarray) -> float:
        if spheres.shape[0] == 0:
            return float("inf")
        _, info = self._probe.command_info(q, self._cn.Spheres(spheres))
        c = info.get("contact")
        return float(c["clearance"]) if c is not None else float("inf")

    def _clearance_to(self, x: np.ndarray, body: np.ndarray) -> np.ndarray:
        """(P,) least distance of points x (P, 3) to the body surface sampled at ``body`` (M, 3)."""
        # |x - b|^2 = |x|^2 + |b|^2 - 2 x.b: one matrix product instead of a (P, M, 3) temporary
        sq = (x * x).sum(1)[:, None] + (body * body).sum(1)[None, :] - 2.0 * (x @ body.T)
        return (np.sqrt(np.maximum(sq, 0.0)) - self._sig_r[None, :]).min(axis=1)

    def _sense(self, body: np.ndarray, spheres: np.ndarray) -> Any:
        """What the range-limited obstacle sensor reports (Spheres, PointCloud or None)."""
        rng_ = self.sensor["obstacle_range"]
        noise = self.sensor["obstacle_noise"]
        self.cloud = np.zeros((0, 3))
        if spheres.shape[0] == 0:
            return None
        centre = self._clearance_to(spheres[:, :3], body)
        near = centre - spheres[:, 3] <= rng_
        c = spheres[:, :3]
        if noise > 0:
            c = c + self.rng.standard_normal(c.shape) * noise
        # velocity by differencing the sensed centres (sphere identity is known here)
        if self._prev_c is not None:
            raw = (c - self._prev_c) / self.dt
            self._vel = self._vel * _VEL_SMOOTHING + raw * (1.0 - _VEL_SMOOTHING)
            # a jump of more than a radius in one tick (a drop after a drag) is no motion
            jumped = np.linalg.norm(c - self._prev_c, axis=1) >= spheres[:, 3]
            self._vel[jumped] = 0.0
        self._prev_c = c.copy()
        if not near.any():
            return None
        if not self.point_model:
            return self._cn.Spheres(np.column_stack([c[near], spheres[near, 3]]), self._vel[near])
        parts = []
        for k in np.flatnonzero(near):
            pts = spheres[k, :3] + self._unit * spheres[k, 3]
            # a sphere wholly within range needs no per-point test
            if centre[k] + spheres[k, 3] > rng_:
                pts = pts[self._clearance_to(pts, body) <= rng_]
            parts.append(pts)
        pts = np.concatenate(parts)
        if noise > 0:
            pts = pts + self.rng.standard_normal(pts.shape) * noise
        self.cloud = pts
        return self._cn.PointCloud(pts) if pts.shape[0] else None

    def advance(self, ticks: int) -> int:
        """Run ``ticks`` ticks of the closed loop; returns the ticks run."""
        ticks = int(ticks)
        if ticks <= 0:
            return 0
        with self.lock:
            n, s = self.n, self.sensor
            # sensor noise for the whole chunk in one go
            noise = self.rng.standard_normal((ticks, n, 3)) * s["noise"]
            drop = self.rng.random((ticks, n)) < s["dropout"]
            outl = self.rng.random((ticks, n)) < s["outlier_rate"]
            big = self.rng.standard_normal((ticks, n, 3)) * s["outlier_scale"] * outl[..., None]
            for k in range(ticks):
                if self.goal_scripted and self._goal_track is not None and self._goal_vel is not None:
                    i = min(self.tick, self._goal_track.shape[0] - 1)
                    self.goal = self._goal_track[i].copy()
                    self._nav.goal = self.goal
                    self._nav.goal_velocity = self._goal_vel[i]
                spheres = self.spheres_at(self.tick)
                body = np.asarray(self.robot.position(self.q, self._sig), dtype=np.float64)
                tips = body[self._tip_idx]
                y = tips + noise[k] + big[k]
                y[drop[k]] = np.nan
                self.q_hat = np.asarray(self.ekf.step(self.u, y), dtype=np.float64)
                seen = self._sense(body, spheres)
                if self.ekf.trusted:
                    self._q_dr = self.q_hat.copy()
                    u, info = self._nav.command_info(self.q_hat, seen)
                    self.u, self.info = np.asarray(u, dtype=np.float64), info
                else:
                    # Safe mode on the dead-reckoned state, as cn.simulate (docs/safety.md).
                    if self._q_dr is None:
                        self._q_dr = self.q_hat.copy()
                    u, info = self._nav.safe_command_info(self._q_dr, seen)
                    self.u, self.info = np.asarray(u, dtype=np.float64), None
                    self._q_dr = np.clip(self._q_dr + self.dt * self.u, self._lo, self._hi)
                self.readings = y
                self.clearance = self._true_clearance(self.q, spheres)
                self.tip_error = float(np.linalg.norm(tips[-1] - self.goal))
                self.history.push(self.tick * self.dt, self.clearance, self.tip_error, self.u)
                self.q = np.clip(self.q + self.dt * self.u, self._lo, self._hi)
                self.tick += 1
        return ticks

    def frame(self) -> Frame:
        """The current state (what the view draws). The true state is the one after the last
        tick's plant update; readings, estimate, command and metrics are those of that tick."""
        with self.lock:
            return Frame(
                t=self.tick * self.dt,
                tick=self.tick,
                q_true=self.q.copy(),
                q_est=self.q_hat.copy(),
                readings=np.array(self.readings, copy=True),
                spheres=self.spheres_at(self.tick),
                cloud=np.array(self.cloud, copy=True),
                goal=self.goal.copy(),
                u=self.u.copy(),
                info=self.info,
                ready=bool(self.ekf.ready),
                active_segments=int(self.ekf.active_segments),
                clearance=self.clearance,
                tip_error=self.tip_error,
            )
