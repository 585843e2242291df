"""The navigator node's core objects, built by the core from a scenario (one definition: the
same as the session's controller half builds them)."""

from __future__ import annotations

from typing import Any

import numpy as np

__all__ = ["build_estimator", "build_navigator", "first_goal"]


def build_estimator(scenario: Any) -> Any:
    """The scenario's multistage EKF (``Scenario.estimator()``: ``[estimator]``, the sensor noise
    as the default measurement variance, the initial estimate)."""
    return scenario.estimator()


def build_navigator(scenario: Any, goal: Any) -> Any:
    """The scenario's navigator (``Scenario.navigator()``: its ``[navigator]`` table) aiming at
    ``goal`` (3,) [m]."""
    nav = scenario.navigator()
    nav.goal = np.asarray(goal, dtype=np.float64)
    return nav


def first_goal(scenario: Any) -> np.ndarray:
    """(3,) the scenario's first goal [m]."""
    return np.asarray(scenario.goal_sequence().target(0.0)[0], dtype=np.float64)
