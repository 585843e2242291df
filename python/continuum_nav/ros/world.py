"""The simulated robot's world for the ``sim`` node: the world half of the one closed loop
(``cn.Session.observe`` / ``cn.Session.apply``: plant, tip sensors, obstacle sensor or camera,
faults, obstacle motion, goal sequence, metrics), with the commands arriving over DDS.

The same Rust code as ``cn.simulate`` draws the same noise in the same order, so a run answered by
a navigator that computes what the session's own controller computes is the simulated run, tick
for tick. A scenario on the Cosserat plant runs on the PyElastica rod (the ``physics`` extra).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from ..world import GoalSequence
from ..world import spheres_at as obstacle_centers

__all__ = ["GoalSequence", "World", "obstacle_centers"]


#: Why the ROS sim world refuses a scenario with the camera map on (one line).
MAP_REFUSED = ("sensor.map: the camera map is not carried over ROS by the sim world (obstacles/points has no per-point "
               "motion); on ROS the map runs in the navigator node on camera/depth, camera/camera_info and camera/pose: "
               "run this scenario with `continuum-nav run`, or set sensor.map.enabled = false")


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
        self.seed = int(self.d.get("seed", 0) if seed is None else seed)
        if (self.d.get("sensor") or {}).get("map", {}).get("enabled"):
            # The map hands the navigator per-point motion that obstacles/points cannot carry; on
            # ROS the map runs in the navigator node, on camera/depth images.
            raise ValueError(MAP_REFUSED)
        plant = None
        if scenario.plant == "cosserat":
            from ..physics import RodPlant

            plant = RodPlant(scenario)
        self.session = _core.Session(scenario, seed=self.seed, record=record, plant=plant)
        s = self.d["sensor"]
        self.points_model = s["obstacle_model"] == "points" or s.get("camera") is not None
        self.obstacles = self.d.get("obstacles") or []
        self.goals = scenario.goal_sequence()
        self.record = record
        self.missed = 0
        self.finished = False
        self._obs: np.ndarray | None = None

    @property
    def t(self) -> float:
        """Time of the next tick [s]."""
        return float(self.session.t)

    @property
    def k(self) -> int:
        """Ticks done."""
        return int(self.session.tick)

    @property
    def q(self) -> np.ndarray:
        """(3N,) true tendon deviations now [m] (measured on the plant)."""
        return np.asarray(self.session.state()["q_true"])

    def observe(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """What the robot's sensors report at the current tick.

        Returns:
            y: (N, 3) tip readings [m], NaN rows missing (noise, dropout, outliers, faults).
            seen: (K', 4) sensed spheres, or (M, 3) sensed surface points for the points model
                and the depth camera.
            goal: (3,) active goal [m].
            spheres: (K, 4) ground-truth spheres.
        """
        o = self.session.observe()
        self._obs = np.asarray(self.session.state()["spheres"])
        seen = o["points"] if self.points_model else o["spheres"]
        return o["readings"], seen, o["goal"], self._obs

    def apply(self, u: np.ndarray | None) -> None:
        """Judges and records the tick, then integrates ``u`` (3N,) [m/s] over dt (each rate
        clipped to its limit; ``None``: no command arrived, zero rates)."""
        if u is None:
            self.missed += 1
        more = self.session.apply(None if u is None else np.asarray(u, dtype=np.float64))
        self.finished = not more

    def clearance(self, q: np.ndarray, spheres: np.ndarray) -> float:
        """Min over the constant-curvature body of q of (distance from backbone to sphere
        surface) - body radius [m]; +inf without spheres."""
        if len(spheres) == 0:
            return float("inf")
        return float(_core.clearance(self.robot, q, spheres))

    def metrics(self) -> dict[str, Any]:
        """The metrics of docs/design.md that the plant side can judge (on the true state), and
        the commands that never arrived."""
        m = dict(self.session.metrics())
        m["missed_commands"] = self.missed
        return m

    def result(self) -> Any:
        """The recorded run (a :class:`continuum_nav.Result`: estimated arrays NaN, the
        controller ran elsewhere)."""
        if not self.record:
            raise RuntimeError("the world was not recording")
        return self.session.result()
