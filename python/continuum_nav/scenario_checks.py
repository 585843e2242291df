"""Warnings about a valid scenario that will probably not do what its author meant
(``continuum-nav validate`` prints them; they never make a scenario invalid).

* a goal out of the arm's reach: a point of the goal farther from the base (the world origin)
  than the arm can be long, ``sum_i (L_i + tendon_max_i)`` (every tendon of every segment at its
  upper limit: the longest straight arm; a bent arm's tip is nearer, the chord of an arc being
  shorter than the arc);
* an obstacle that starts in collision: its sphere at t = 0 overlaps the body in the initial true
  configuration (``[initial] q``, straight by default), judged by the core's clearance (dense
  backbone samples refined on the continuous backbone, minus the body radius).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core
from ._core import Scenario

__all__ = ["circle_points", "reach", "scenario_warnings"]


def reach(robot: Any) -> float:
    """The farthest any body point can be from the base [m]: ``sum_i (L_i + tendon_max_i)``."""
    return float(sum(seg["length"] + seg["tendon_max"] for seg in robot.segments))


def circle_points(circle: dict[str, Any], n: int = 360) -> np.ndarray:
    """(n, 3) points [m] of a circular goal (``center``, ``radius``, ``normal``)."""
    c = np.asarray(circle["center"], dtype=float)
    normal = np.asarray(circle.get("normal", (0.0, 0.0, 1.0)), dtype=float)
    normal /= np.linalg.norm(normal)
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(normal, helper)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(normal, e1)
    a = np.linspace(0.0, 2.0 * np.pi, n, endpoint=False)[:, None]
    return c + float(circle["radius"]) * (np.cos(a) * e1 + np.sin(a) * e2)


def _fmt_point(p: np.ndarray) -> str:
    return "(" + ", ".join(f"{v:g}" for v in np.round(p, 6)) + ")"


def scenario_warnings(scenario: Scenario) -> list[str]:
    """One line per likely mistake in ``scenario`` (empty: nothing to warn about), each naming the
    key path (``goals[1]``, ``obstacles[0]``)."""
    robot = scenario.robot()
    d = scenario.to_dict()
    out: list[str] = []
    limit = reach(robot)
    for i, goal in enumerate(d.get("goals") or []):
        if goal.get("position") is not None:
            pts = np.asarray([goal["position"]], dtype=float)
        else:
            pts = circle_points(goal["circle"])
        dist = np.linalg.norm(pts, axis=1)
        k = int(np.argmax(dist))
        if dist[k] > limit:
            what = "position" if goal.get("position") is not None else "circle"
            out.append(f"goals[{i}]: {what} {_fmt_point(pts[k])} is {dist[k]:.3g} m from the base, beyond the arm's "
                       f"reach of {limit:.3g} m (total length with the tendons at their upper limit): unreachable")
    obstacles = d.get("obstacles") or []
    if obstacles:
        q0 = np.asarray((d.get("initial") or {}).get("q") or np.zeros(robot.n_tendons), dtype=float)
        spheres = np.asarray(_core.spheres_at(scenario, [0.0]), dtype=float)[0]  # (K, 4) at t = 0
        for k, sphere in enumerate(spheres):
            c = float(_core.clearance(robot, q0, sphere.reshape(1, 4)))
            if c < 0.0:
                out.append(f"obstacles[{k}]: starts in collision with the initial configuration "
                           f"(body clearance {c * 1e3:.1f} mm at t = 0)")
    return out
