"""The live closed loop of the 3D view: the Rust ``cn.Session`` stepped in chunks.

The loop is the one of ``cn.simulate`` (plant, sensors, faults, tracker, estimator, supervisor,
navigator, metrics), so a live run of a scenario is the simulated run tick for tick until the user
changes something. What the panel may change goes to the session: the navigator's method and gains
(from the next tick), the sensor settings (from the next tick), a dragged goal or obstacle; the
estimator settings take effect at the next :meth:`LiveLoop.reset` (a new filter restarts the
multistage convergence). Goal sequences advance live as in a run.

A scenario on the Cosserat plant runs on the PyElastica rod (the ``physics`` extra), as in a run:
slow, but the same loop. Live, the session runs on past the scenario's duration (up to
:data:`LIVE_SECONDS`) and does not stop at the goal. A dragged obstacle moves in the sensors and the clearance metric; the
rod's contact model keeps the scenario's motion.
"""

from __future__ import annotations

import threading
from typing import Any

import numpy as np

from ..world import spheres_at
from .frame import Frame, History

__all__ = ["LIVE_SECONDS", "LiveLoop", "NAV_GAINS"]

#: Navigator keys the panel offers as sliders (all numeric [navigator] keys).
NAV_GAINS = ("gain", "max_tip_speed", "c", "rb", "eta", "rho0", "max_repulsive_speed",
             "damping", "barrier_distance", "barrier_margin", "barrier_rate")
#: Seconds a live session runs before it stops (at least the scenario's duration).
LIVE_SECONDS = 3600.0
#: [estimator] keys the panel may change (applied at the next reset).
ESTIMATOR_KEYS = ("process_noise", "measurement_noise", "threshold")
#: [sensor] keys the panel may change (applied from the next tick).
SENSOR_KEYS = ("noise", "dropout", "outlier_rate", "outlier_scale", "obstacle_range", "obstacle_noise")


class LiveLoop:
    """A scenario's closed loop, stepped in chunks, with everything the panel may change.

    All public methods are thread-safe (the viewer's callbacks run in other threads).

    Args:
        scenario: a :class:`continuum_nav.Scenario`.
        method: "guarded", "electric", "magnetic" or "none"; default: the scenario's.
        seed: seed of the sensor noise; default: the scenario's.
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
        nav = dict(d.get("navigator") or {})
        self.method = str(method or nav.pop("method", "guarded"))
        nav.pop("method", None)
        self.gains: dict[str, Any] = nav
        s = d.get("sensor") or {}
        self.sensor = {k: float(s[k]) for k in SENSOR_KEYS if k in s}
        self.point_model = s.get("obstacle_model", "spheres") == "points" or s.get("camera") is not None
        e = d.get("estimator") or {}
        self.estimator: dict[str, float | None] = {k: e.get(k) for k in ESTIMATOR_KEYS}
        self.estimator["measurement_noise"] = float(scenario.measurement_variance)  # the core's default R
        self.goals = [np.asarray(g["position"] if g.get("position") is not None else g["circle"]["center"], dtype=np.float64)
                      for g in (d.get("goals") or [])]
        self.obstacle_radii = np.asarray([o["radius"] for o in d.get("obstacles") or []], dtype=np.float64)
        self.n_obstacles = len(self.obstacle_radii)
        self._placed: dict[int, np.ndarray] = {}
        self._goal_override: np.ndarray | None = None
        self.history = History(self.n3)
        self.reset()

    # ---------------------------------------------------------------- construction helpers

    def _scenario(self, estimator: dict[str, float | None] | None = None) -> Any:
        """The scenario with the panel's estimator and sensor settings (validated by the core)."""
        d = dict(self._d)
        est = {**(d.get("estimator") or {}), **{k: v for k, v in (estimator or self.estimator).items() if v is not None}}
        d["estimator"] = est
        d["sensor"] = {**(d.get("sensor") or {}), **self.sensor}
        d["navigator"] = {**self.gains, "method": self.method}
        # Live, the loop runs on after the scenario's end (the user is still there).
        d["duration"] = max(float(d.get("duration", 0.0)), LIVE_SECONDS)
        d["stop_at_goal"] = False
        return self._cn.Scenario.from_dict(d)

    def _session(self, scenario: Any) -> Any:
        plant = None
        if scenario.plant == "cosserat":
            from ..physics import RodPlant

            plant = RodPlant(scenario)
        return self._cn.Session(scenario, method=self.method, seed=self.seed, record=False, plant=plant)

    # ---------------------------------------------------------------- controls

    def reset(self) -> None:
        """Back to the scenario's start: initial state, a new estimator (with the current estimator
        settings), the noise seed, time 0. Goal, obstacle placements and gains are kept."""
        with self.lock:
            self.session = self._session(self._scenario())
            for k, c in self._placed.items():
                self.session.place_obstacle(k, c)
            if self._goal_override is not None:
                self.session.set_goal(self._goal_override)
            self.history.clear()
            self._state = self.session.state()

    @property
    def goal_scripted(self) -> bool:
        """The goal follows the scenario's goals (not one set by hand)."""
        return self._goal_override is None

    @property
    def psp_sigmas(self) -> np.ndarray:
        """Body coordinates of the navigator's potential surface points."""
        return np.asarray(self.session.psp_sigmas, dtype=np.float64)

    def set_method(self, method: str) -> None:
        """Switch the navigator method ("guarded", "electric", "magnetic", "none") from the next
        tick; ValueError if unknown (the old navigator stays)."""
        with self.lock:
            self.session.set_navigator(method, **self.gains)
            self.method = method

    def set_gain(self, key: str, value: float) -> None:
        """Change one [navigator] key from the next tick. Raises ValueError (naming the key) and
        keeps the old navigator when the core rejects the value."""
        with self.lock:
            gains = {**self.gains, key: value}
            self.session.set_navigator(self.method, **gains)
            self.gains = gains

    def set_estimator(self, key: str, value: float) -> None:
        """Change process_noise [m^2], measurement_noise [m^2] or threshold [m]; takes effect at the
        next :meth:`reset`. Validated now (ValueError naming the key)."""
        with self.lock:
            if key not in self.estimator:
                raise ValueError(f"estimator: unknown key {key!r}; expected one of {', '.join(self.estimator)}")
            est = {**self.estimator, key: float(value)}
            self._scenario(est)  # the core validates
            self.estimator = est

    def set_sensor(self, key: str, value: float) -> None:
        """Change a [sensor] key (noise [m], dropout, outlier_rate, outlier_scale [m],
        obstacle_range [m], obstacle_noise [m]) from the next tick; validated by the core."""
        with self.lock:
            if key not in SENSOR_KEYS:
                raise ValueError(f"sensor: unknown key {key!r}; expected one of {', '.join(SENSOR_KEYS)}")
            self.session.set_sensor(**{key: value})
            self.sensor[key] = float(value)

    def set_goal(self, position: Any) -> None:
        """Hold the goal at ``position`` (3,) [m]; the navigator follows from the next tick."""
        with self.lock:
            g = np.asarray(position, dtype=np.float64).reshape(3).copy()
            self.session.set_goal(g)
            self._goal_override = g

    def follow_scenario_goal(self) -> None:
        """Let the goal follow the scenario's goals again."""
        with self.lock:
            self.session.set_goal(None)
            self._goal_override = None

    def place_obstacle(self, k: int, center: Any) -> None:
        """Put obstacle k at ``center`` (3,) [m]; it stays there (its scripted motion stops)."""
        with self.lock:
            c = np.asarray(center, dtype=np.float64).reshape(3).copy()
            self.session.place_obstacle(int(k), c)
            self._placed[int(k)] = c

    def restore_obstacles(self) -> None:
        """Give every obstacle back its scripted motion."""
        with self.lock:
            self.session.restore_obstacles()
            self._placed.clear()

    # ---------------------------------------------------------------- the loop

    def spheres_at(self, tick: int) -> np.ndarray:
        """(K, 4) true spheres at ``tick`` (scripted motion or the user's placement)."""
        s = np.asarray(spheres_at(self._d.get("obstacles") or [], tick * self.dt), dtype=np.float64).reshape(self.n_obstacles, 4)
        for k, c in self._placed.items():
            s[k, :3] = c
        return s

    def advance(self, ticks: int) -> int:
        """Run up to ``ticks`` ticks of the closed loop; returns the ticks run."""
        ticks = int(ticks)
        if ticks <= 0:
            return 0
        with self.lock:
            h = self.session.advance(ticks, history=True)
            self.history.extend(h["t"], h["clearance"], h["tip_error"], h["commands"])
            self._state = self.session.state()
            return len(h["t"])

    @property
    def tick(self) -> int:
        return int(self._state["tick"])

    @property
    def q(self) -> np.ndarray:
        """(3N,) true tendon deviations now [m]."""
        return self._state["q_true"]

    @property
    def q_hat(self) -> np.ndarray:
        return self._state["q_est"]

    @property
    def readings(self) -> np.ndarray:
        """(N, 3) tip readings of the last tick [m]."""
        return self._state["readings"]

    @property
    def goal(self) -> np.ndarray:
        return self._state["goal"]

    @property
    def clearance(self) -> float:
        return float(self._state["clearance"])

    @property
    def tip_error(self) -> float:
        return float(self._state["tip_error"])

    def frame(self) -> Frame:
        """The current state (what the view draws). The true state is the one after the last
        tick's plant update; readings, estimate, command and metrics are those of that tick."""
        with self.lock:
            s = self._state
            info = s["info"] if s["info"] is not None and s["info"]["mode"] == "navigate" else None
            spheres = s["spheres"] if s["tick"] > 0 else self.spheres_at(0)
            return Frame(
                t=float(s["t"]),
                tick=int(s["tick"]),
                q_true=s["q_true"].copy(),
                q_est=s["q_est"].copy(),
                readings=np.array(s["readings"], copy=True),
                spheres=np.array(spheres, copy=True),
                cloud=np.array(s["cloud"], copy=True),
                goal=s["goal"].copy(),
                u=s["command"].copy(),
                info=info,
                ready=bool(s["ready"]),
                active_segments=int(s["active_segments"]),
                clearance=float(s["clearance"]),
                tip_error=float(s["tip_error"]),
            )
