"""The feasibility oracle (continuum_nav.bench.oracle): OMPL's RRT-Connect in tendon space with the
Rust clearance as its validity checker. It finds a way round an obstacle that blocks the straight
tendon-space line, says "not found" for a goal inside an obstacle, and does not judge moving worlds."""

from __future__ import annotations

import continuum_nav as cn
import numpy as np
import pytest

pytest.importorskip("ompl")
from continuum_nav.bench import generate  # noqa: E402
from continuum_nav.bench import oracle  # noqa: E402


def _limits(robot):
    lim = np.asarray(robot.tendon_limits, dtype=float)
    return lim[:, 0] + oracle.BAND, lim[:, 1] - oracle.BAND


def test_the_planner_goes_round_what_blocks_the_straight_line() -> None:
    robot = cn.Robot.uniform()
    lo, hi = _limits(robot)
    q0 = np.zeros(9)
    qg = np.array([0.008, -0.004, -0.004, 0.008, -0.004, -0.004, 0.0, 0.0, 0.0])
    sphere = np.array([[*robot.position(0.5 * qg, 3.0), 0.015]])
    line = [float(cn._core.clearance(robot, s * qg, sphere)) for s in np.linspace(0.0, 1.0, 41)]
    assert min(line) < 0.0 < min(line[0], line[-1])  # the straight line collides, its ends do not
    reached = oracle.plan_leg(robot, q0, [qg], sphere, lo, hi, 2.0, 0)
    assert reached is not None and np.allclose(reached, qg)


def test_a_goal_inside_an_obstacle_is_not_found_and_a_free_case_is() -> None:
    case = generate("trap", 1, seed=5)[0]
    assert oracle.verdict(case, budget=1.0)["feasible"] is True
    blocked = {**case, "obstacles": [{"center": case["goals"][0]["position"], "radius": 0.01}]}
    v = oracle.verdict(blocked, budget=1.0)
    assert v["feasible"] is False and "no valid goal state" in v["reason"]


def test_moving_worlds_are_not_judged() -> None:
    case = generate("moving", 1, seed=5)[0]
    assert oracle.verdict(case)["feasible"] is None
