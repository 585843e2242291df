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


def test_a_cloud_case_is_judged_as_sensed_too() -> None:
    from continuum_nav.bench.case_ids import case_scenario

    # a committed point-cloud case whose goal keeps the margin from the true spheres but not from
    # the sampled points grown by the navigator's unseen-surface bound
    case = case_scenario("point-cloud-0-0082")
    grown = oracle.sensed_spheres(case)
    assert grown is not None and len(grown) == 64 * len(case["obstacles"])
    spheres = oracle._static_spheres(case)
    # every sample lies on its sphere; the bound is a third of a lattice spacing or so (> 0)
    d = np.linalg.norm(grown[:, None, :3] - spheres[None, :, :3], axis=-1) - spheres[None, :, 3]
    assert np.abs(d).min(axis=1).max() < 1e-9 and (grown[:, 3] > 1e-3).all()
    # the bound is the core's: a third of sqrt(3) times the mean nearest-neighbour distance among
    # the 6 points nearest to each sample (itself included), computed here apart
    pts = grown[:, :3]
    near = np.argsort(np.linalg.norm(pts[:, None] - pts[None], axis=-1), axis=1)[:, :6]
    group = pts[near]
    gaps = np.linalg.norm(group[:, :, None] - group[:, None], axis=-1) + np.diag([np.inf] * 6)
    np.testing.assert_allclose(grown[:, 3], gaps.min(axis=2).mean(axis=1) / np.sqrt(3), rtol=1e-12)
    assert oracle.verdict(case)["feasible"] is True
    sensed = oracle.verdict(case, world="sensed")
    assert sensed["feasible"] is False and "no valid goal state" in sensed["reason"]
    whole = {**case, "sensor": {**case["sensor"], "obstacle_model": "spheres"}}
    assert oracle.sensed_spheres(whole) is None and oracle.verdict(whole, world="sensed")["feasible"] is True
    with pytest.raises(ValueError, match="world"):
        oracle.verdict(case, world="seen")
