"""The scenario's world over time for the Cosserat loop: the core's goal sequence and obstacle
motion (:mod:`continuum_nav.world`), so that it sees the same goals and sphere trajectories as
``cn.simulate`` on the constant-curvature plant."""

from __future__ import annotations

from typing import Any

import numpy as np

from ..world import GoalSequence, spheres_at

__all__ = ["GoalSequence", "obstacle_center", "spheres_at"]


def obstacle_center(o: dict[str, Any], t: float) -> np.ndarray:
    """(3,) centre of obstacle ``o`` (a ``[[obstacles]]`` entry) at time t [s]."""
    return spheres_at([o], t)[0, :3]
