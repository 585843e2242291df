"""The scenario's world over time for the Python loop: goal sequence and obstacle motion.

Ports of ``GoalSequence`` and ``obstacle_center`` of the Rust closed loop
(crates/continuum-nav-core/src/simulation.rs), so that the Cosserat loop sees the same goals and
the same sphere trajectories as ``cn.simulate`` on the constant-curvature plant (checked against
the Rust arrays in tests/test_physics.py). They work on the plain scenario dict
(``Scenario.to_dict()``); units m, s.
"""

from __future__ import annotations

from typing import Any

import numpy as np


def obstacle_center(o: dict[str, Any], t: float) -> np.ndarray:
    """(3,) centre of obstacle ``o`` (a ``[[obstacles]]`` entry) at time t [s]."""
    c = np.asarray(o["center"], dtype=float)
    tau = max(t - float(o.get("start", 0.0) or 0.0), 0.0)
    sn = o.get("sinusoid")
    if sn:
        phase = float(sn.get("phase", 0.0) or 0.0)
        w = np.sin(2.0 * np.pi * tau / float(sn["period"]) + phase) - np.sin(phase)
        return c + np.asarray(sn["amplitude"], dtype=float) * w
    waypoints = o.get("waypoints") or []
    if not waypoints:
        return c
    path = o.get("path", "once") or "once"
    pts = [c] + [np.asarray(w, dtype=float) for w in waypoints]
    if path == "loop":
        pts.append(c)
    seglens = [float(np.linalg.norm(b - a)) for a, b in zip(pts[:-1], pts[1:])]
    total = sum(seglens)
    if total <= 0.0:
        return c
    d = float(o.get("speed") or 0.0) * tau
    if path == "once":
        d = min(d, total)
    elif path == "loop":
        d %= total
    else:  # pingpong
        d %= 2.0 * total
        if d > total:
            d = 2.0 * total - d
    for k, ln in enumerate(seglens):
        if d <= ln or k == len(seglens) - 1:
            f = min(d / ln, 1.0) if ln > 0 else 0.0
            return pts[k] + (pts[k + 1] - pts[k]) * f
        d -= ln
    return pts[-1]


def spheres_at(obstacles: list[dict[str, Any]], t: float) -> np.ndarray:
    """(K, 4) spheres (x, y, z, r) of the scenario at time t."""
    if not obstacles:
        return np.zeros((0, 4))
    return np.array([[*obstacle_center(o, t), float(o["radius"])] for o in obstacles])


def _perpendicular(n: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to n, the projection of ``hint`` (or of another axis)."""
    v = hint - n * float(n @ hint)
    if np.linalg.norm(v) < 1e-9:
        alt = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        v = alt - n * float(n @ alt)
    return v / np.linalg.norm(v)


class GoalSequence:
    """The ``[[goals]]`` of a scenario: which goal is active and where it is (see the Rust docs:
    a goal moves on after ``duration``, or ``hold`` seconds after it was first reached)."""

    def __init__(self, goals: list[dict[str, Any]]) -> None:
        if not goals:
            raise ValueError("goals: expected at least one goal, got 0")
        self.goals = goals
        self.index = 0
        self.started = 0.0
        self.reached_at: float | None = None
        self.reached: list[float | None] = [None] * len(goals)

    def target(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (3,), velocity (3,)) of the active goal at time t."""
        g = self.goals[self.index]
        if g.get("position") is not None:
            return np.asarray(g["position"], dtype=float), np.zeros(3)
        c = g["circle"]
        n = np.asarray(c.get("normal", [0.0, 0.0, 1.0]), dtype=float)
        n = n / np.linalg.norm(n)
        e1 = _perpendicular(n, np.array([1.0, 0.0, 0.0]))
        e2 = np.cross(n, e1)
        w = 2.0 * np.pi / float(c["period"])
        a = w * (t - self.started) + float(c.get("phase", 0.0) or 0.0)
        r = float(c["radius"])
        p = np.asarray(c["center"], dtype=float) + (e1 * np.cos(a) + e2 * np.sin(a)) * r
        v = (-e1 * np.sin(a) + e2 * np.cos(a)) * (r * w)
        return p, v

    def advance(self, t: float, tip_error: float, tolerance: float) -> None:
        g = self.goals[self.index]
        if g.get("position") is not None and tip_error < tolerance and self.reached_at is None:
            self.reached_at = t
            if self.reached[self.index] is None:
                self.reached[self.index] = t
        if self.index + 1 >= len(self.goals):
            return
        by_time = g.get("duration") is not None and t - self.started >= float(g["duration"])
        by_reach = g.get("hold") is not None and self.reached_at is not None and t - self.reached_at >= float(g["hold"])
        if by_time or by_reach:
            self.index += 1
            self.started = t
            self.reached_at = None

    def finished(self, t: float) -> bool:
        g = self.goals[self.index]
        return (self.index + 1 == len(self.goals) and self.reached_at is not None
                and t - self.reached_at >= float(g.get("hold") or 0.0))
