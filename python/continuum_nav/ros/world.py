"""The simulated robot's world for the ``sim`` node: plant, tip sensors, obstacle sensor,
obstacle motion, goal sequence and metrics, as ``cn.simulate`` runs them in Rust.

This is a slow path by necessity: over DDS the loop is split between two processes, so the
plant side steps once per tick in Python. It is vectorised with numpy per tick and calls Rust
for the kinematics (``Robot.tips``, ``Robot.position``, ``Robot.arc_lengths``), the obstacle
motion (``spheres_at``) and the body clearance (``clearance``).
The random draws follow the scenario's sensor table but not Rust's generator, so a run matches
``cn.simulate`` statistically, not bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .. import _core
from ..world import GoalSequence
from ..world import spheres_at as obstacle_centers

__all__ = ["GoalSequence", "World", "fibonacci_sphere", "obstacle_centers"]


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) points evenly spread on the unit sphere (the Rust sensor's lattice)."""
    k = np.arange(n, dtype=np.float64)
    z = 1.0 - 2.0 * (k + 0.5) / n
    r = np.sqrt(1.0 - z * z)
    a = math.pi * (3.0 - math.sqrt(5.0)) * k
    return np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)


class World:
    """Plant, sensors, obstacles, goals and the run's metrics; one :meth:`observe` and one
    :meth:`apply` per tick.

    Args:
        scenario: a :class:`continuum_nav.Scenario`.
        seed: seed of the sensor noise (default: the scenario's).
        record: keep per-tick arrays (for an MCAP log); off, only the metrics are kept.
    """

    def __init__(self, scenario: Any, seed: int | None = None, record: bool = False):
        self.scenario = scenario
        self.d = scenario.to_dict()
        self.robot = scenario.robot()
        self.n = self.robot.n_segments
        self.dt = float(scenario.dt)
        self.tolerance = float(scenario.goal_tolerance)
        self.seed = int(self.d.get("seed", 0) if seed is None else seed)
        self.rng = np.random.default_rng(self.seed)
        q0 = self.d.get("initial", {}).get("q") or [0.0] * (3 * self.n)
        self.q = np.asarray(q0, dtype=np.float64)
        self.limits = np.asarray(self.robot.tendon_limits, dtype=np.float64)  # (3N, 2)
        self.rate_limits = np.asarray(self.robot.rate_limits, dtype=np.float64)
        self.lengths = np.asarray(self.robot.lengths, dtype=np.float64)
        s = self.d["sensor"]
        self.sensor = s
        self.points_model = s["obstacle_model"] == "points"
        self.unit = fibonacci_sphere(int(s["points_per_obstacle"]))
        self.obstacles = self.d.get("obstacles") or []
        self.goals = GoalSequence(self.d["goals"])
        radii = np.asarray(self.robot.radii, dtype=np.float64)
        # Obstacle sensor on the body (as in Rust: backbone_sigmas(10)).
        self.sense_sigmas = np.asarray(self.robot.backbone_sigmas(10), dtype=np.float64)
        self.sense_radii = radii[np.minimum(np.floor(self.sense_sigmas).astype(int), self.n - 1)]
        self.k = 0
        self.record = record
        self.rec: dict[str, list[Any]] = {k: [] for k in ("t", "q_true", "commands", "measurements", "tips_true",
                                                          "goals", "spheres", "clearance", "tip_error")}
        self._min_clear = math.inf
        self._len_max = 0.0
        self._len_sum = 0.0
        self._path = 0.0
        self._last_tip: np.ndarray | None = None
        self._tip_error = math.nan
        self.missed = 0
        self.finished = False
        self._obs: np.ndarray | None = None
        self._goal: np.ndarray | None = None
        self._tips: np.ndarray | None = None
        self._y: np.ndarray | None = None

    @property
    def t(self) -> float:
        return self.k * self.dt

    # ----------------------------------------------------------------------------- one tick

    def observe(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the robot's sensors report at the current tick.

        Returns:
            y: (N, 3) tip readings [m], NaN rows missing (noise, dropout, outliers per [sensor]).
            seen: (K', 4) sensed spheres, or (M, 3) sensed surface points for the points model.
            goal: (3,) active goal [m].
            spheres: (K, 4) ground-truth spheres.
        """
        t = self.t
        tips = np.asarray(self.robot.tips(self.q), dtype=np.float64)
        s = self.sensor
        n = self.n
        u = self.rng.random((n, 2))
        e = self.rng.standard_normal((n, 3))
        o = self.rng.standard_normal((n, 3))
        y = tips + e * s["noise"] + (u[:, 1:2] < s["outlier_rate"]) * o * s["outlier_scale"]
        y[u[:, 0] < s["dropout"]] = np.nan
        spheres = obstacle_centers(self.obstacles, t)
        seen = self._sense(spheres)
        goal, _ = self.goals.target(t)
        self._obs, self._goal, self._tips, self._y = spheres, goal, tips, y
        return y, seen, goal, spheres

    def _sense(self, spheres: np.ndarray) -> np.ndarray:
        s = self.sensor
        rng_ = float(s["obstacle_range"])
        body = np.asarray(self.robot.position(self.q, self.sense_sigmas), dtype=np.float64)

        def clearance(x: np.ndarray) -> np.ndarray:  # (P, 3) -> (P,) min over body surface
            d = np.linalg.norm(x[:, None, :] - body[None, :, :], axis=2) - self.sense_radii[None, :]
            return d.min(axis=1)

        if len(spheres) == 0:
            return np.zeros((0, 3 if self.points_model else 4))
        vis = clearance(spheres[:, :3]) - spheres[:, 3] <= rng_
        noise = float(s["obstacle_noise"])
        if not self.points_model:
            seen = spheres[vis].copy()
            if noise > 0:
                seen[:, :3] += self.rng.standard_normal((len(seen), 3)) * noise
            return seen
        sv = spheres[vis]
        pts = (sv[:, None, :3] + self.unit[None, :, :] * sv[:, None, 3:4]).reshape(-1, 3)
        pts = pts[clearance(pts) <= rng_] if len(pts) else pts
        if noise > 0 and len(pts):
            pts = pts + self.rng.standard_normal(pts.shape) * noise
        return pts

    def apply(self, u: np.ndarray | None) -> None:
        """Records the tick, advances the goals and integrates ``u`` (3N,) [m/s] over dt
        (``None``: no command arrived, zero rates), clamped to the rate and tendon limits."""
        t = self.t
        if u is None:
            self.missed += 1
            u = np.zeros(3 * self.n)
        u = np.clip(np.nan_to_num(np.asarray(u, dtype=np.float64), nan=0.0), -self.rate_limits, self.rate_limits)
        tips, goal, spheres = self._tips, self._goal, self._obs
        assert tips is not None and goal is not None and spheres is not None, "observe() before apply()"
        tip = tips[-1]
        tip_error = float(np.linalg.norm(tip - goal))
        clear = self.clearance(self.q, spheres)
        self._min_clear = min(self._min_clear, clear)
        dev = np.abs(np.asarray(self.robot.arc_lengths(self.q), dtype=np.float64) - self.lengths)
        self._len_max = max(self._len_max, float(dev.max()))
        self._len_sum += float(dev.sum())
        if self._last_tip is not None:
            self._path += float(np.linalg.norm(tip - self._last_tip))
        self._last_tip = tip
        self._tip_error = tip_error
        if self.record:
            for key, v in (("t", t), ("q_true", self.q.copy()), ("commands", u), ("measurements", self._y),
                           ("tips_true", tips), ("goals", goal), ("spheres", spheres), ("clearance", clear),
                           ("tip_error", tip_error)):
                self.rec[key].append(v)
        self.goals.advance(t, tip_error, self.tolerance)
        self.k += 1
        if self.d.get("stop_at_goal") and self.goals.finished(t):
            self.finished = True
            return
        self.q = np.clip(self.q + self.dt * u, self.limits[:, 0], self.limits[:, 1])

    def clearance(self, q: np.ndarray, spheres: np.ndarray) -> float:
        """Min over the body of (distance from backbone to sphere surface) - body radius [m];
        +inf without spheres."""
        if len(spheres) == 0:
            return math.inf
        # The core's clearance: sampled and refined on the continuous backbone, as in cn.simulate.
        return float(_core.clearance(self.robot, q, spheres))

    # ------------------------------------------------------------------------------ results

    def metrics(self) -> dict[str, Any]:
        """The metrics of docs/design.md that the plant side can judge (on the true state)."""
        position_goals = sum(1 for g in self.d["goals"] if g.get("position") is not None)
        reached_list = self.goals.reached
        goals_reached = sum(1 for r in reached_list if r is not None)
        reached = position_goals > 0 and goals_reached == position_goals
        ticks = self.k
        return {
            "seed": self.seed,
            "ticks": ticks,
            "duration": (ticks - 1) * self.dt if ticks else 0.0,
            "collided": self._min_clear < 0.0,
            "min_clearance": self._min_clear,
            "reached": reached,
            "goals_reached": goals_reached,
            "position_goals": position_goals,
            "time_to_goal": next((r for r in reversed(reached_list) if r is not None), None) if reached else None,
            "final_tip_error": self._tip_error,
            "path_length": self._path,
            "max_length_change": self._len_max,
            "mean_length_change": self._len_sum / max(ticks * self.n, 1),
            "missed_commands": self.missed,
        }
