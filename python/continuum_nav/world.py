"""The simulated world for loops that run outside ``simulate`` (the ROS 2 sim node, the Cosserat
plant, the live view): the core's goal sequence and obstacle motion, so every loop sees the same
goals and the same sphere trajectories as ``cn.simulate``."""

from __future__ import annotations

from typing import Any

import numpy as np

from . import _core

__all__ = ["GoalSequence", "spheres_at"]


def GoalSequence(goals: list[dict[str, Any]]) -> _core.GoalSequence:  # noqa: N802 - a constructor
    """The core's goal sequence of ``[[goals]]`` tables (``target(t)``, ``advance``, ``finished``,
    ``index``, ``reached``); the goals are validated as in a scenario file."""
    return _core.Scenario.from_dict({"goals": goals}).goal_sequence()


def spheres_at(obstacles: list[dict[str, Any]], t: float) -> np.ndarray:
    """(K, 4) spheres (x, y, z, r) [m] of ``[[obstacles]]`` tables at time t [s]."""
    if not obstacles:
        return np.zeros((0, 4))
    if not isinstance(t, (int, float, np.integer, np.floating)) or isinstance(t, (bool, np.bool_)):
        raise TypeError(f"t: expected a time [s], got {type(t).__name__}")
    return np.asarray(_core.spheres_at(obstacles, [t]), dtype=np.float64)[0]
