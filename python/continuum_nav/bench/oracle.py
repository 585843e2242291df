"""A feasibility oracle for benchmark cases: an offline motion planner in tendon space (OMPL's
RRT-Connect, ``pip install ompl``) that says whether a case's goals can be reached at all, so that a
navigator's misses on cases the planner solves are the navigator's, and those on cases it does
not solve may be the case's.

The planner sees what no navigator sees: the whole static world at once (every sphere of the case,
whatever the sensor), and no time. A state is valid when every tendon deviation is within its
limits less :data:`~continuum_nav.navigation.LIMIT_BAND`-like :data:`BAND` and the body clears every
sphere by at least :data:`MARGIN` (the default navigator's barrier margin, so "feasible" means
feasible for a navigator that keeps that margin), by the Rust clearance (``_core.clearance``,
continuous backbone, refined). Goal states: tendon states whose tip lies within half the goal
tolerance of the goal, found by damped least squares on the tip position from seeded random
starts (:data:`GOAL_SEEDS`), valid ones only; the planner joins the start to any of them within the
time budget. A goal sequence is planned leg by leg from the previous leg's goal state. Cases with
moving obstacles, shapes or a camera-only world get the verdict ``None`` (not judged: a static
planner cannot speak for them).

Verdicts: ``True`` (a path found), ``False`` (no valid goal state, or none joined within the
budget: *not found*, which is not a proof of infeasibility), ``None`` (not judged).

*As sensed* (``world="sensed"``): a case whose obstacle sensor reports sampled surface points
(``sensor.obstacle_model = "points"``) is judged a second time against what the navigator is
given: every sample point the sensor makes of the spheres (taken from the sensor itself, with
its range opened to the whole workspace so that every sphere is sampled), each grown by the
navigator's unseen-surface bound at that point (``PointCloud.unseen_surface``, the core's
``safety::hidden_surface`` term: ``spacing / sqrt(3)``, ``spacing`` the mean nearest-neighbour
distance among the 6 points nearest to it). A state valid as sensed keeps the margin from that bound, as the navigator's
barrier rows and escape planner must; a case feasible with the true spheres but not as sensed is
one no navigator that keeps its guarantee with that sensor could finish. For spheres seen whole
the two verdicts are the same case.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import continuum_nav as cn

MARGIN = 0.004  #: clearance every planned state keeps [m] (the default barrier margin)
BAND = 2e-4  #: tendon limits pulled in by this much [m]
GOAL_SEEDS = 24  #: random starts of the goal-state search
RESOLUTION = 0.005  #: motion checking resolution, a fraction of the state space's extent


def _robot(case: dict[str, Any]):
    return cn.Scenario.from_dict(case).robot()


def _static_spheres(case: dict[str, Any]) -> np.ndarray | None:
    """(K, 4) spheres of a static world, None when anything moves or is not a sphere."""
    if case.get("boxes") or case.get("planes") or case.get("capsules") or case.get("shapes"):
        return None
    rows = []
    for o in case.get("obstacles", []):
        if o.get("waypoints") or o.get("sinusoid"):
            return None
        rows.append([*o["center"], o["radius"]])
    return np.array(rows, dtype=float).reshape(-1, 4)


#: The sensor's range while sampling the sensed world [m]: every sphere of a case is sampled.
OPEN_RANGE = 10.0


def sensed_spheres(case: dict[str, Any]) -> np.ndarray | None:
    """(M, 4) the sample points the case's obstacle sensor makes of its spheres, each with the
    unseen-surface bound at it as radius [m]; None when the sensor sees whole spheres (or the world
    is not a static sphere world)."""
    sensor = case.get("sensor") or {}
    if sensor.get("obstacle_model") != "points" or _static_spheres(case) is None:
        return None
    opened = {**case, "sensor": {**sensor, "obstacle_range": OPEN_RANGE}}
    points = np.asarray(cn.Session(cn.Scenario.from_dict(opened)).observe()["points"], dtype=float).reshape(-1, 3)
    # the navigator's own bound at each sample (the core's PointCloud.unseen_surface)
    return np.column_stack([points, cn.PointCloud(points).unseen_surface(points)])


def _clearance(robot, q: np.ndarray, spheres: np.ndarray) -> float:
    if len(spheres) == 0:
        return float("inf")
    return float(cn._core.clearance(robot, q, spheres))


def goal_states(robot, goal: np.ndarray, tolerance: float, spheres: np.ndarray, rng: np.random.Generator,
                lo: np.ndarray, hi: np.ndarray, seeds: int = GOAL_SEEDS) -> list[np.ndarray]:
    """Valid tendon states (3N,) whose tip is within ``tolerance / 2`` of ``goal`` (3,) [m]."""
    n = robot.n_segments
    found: list[np.ndarray] = []
    for _ in range(seeds):
        q = rng.uniform(lo, hi)
        for _it in range(60):
            _, jac = robot.pose_jacobian(q, np.array([float(n)]))
            err = goal - robot.position(q, float(n))
            if np.linalg.norm(err) < 0.25 * tolerance:
                break
            j = jac[0]
            dq = j.T @ np.linalg.solve(j @ j.T + 1e-6 * np.eye(3), err)
            q = np.clip(q + dq, lo, hi)
        if np.linalg.norm(goal - robot.position(q, float(n))) <= 0.5 * tolerance and _clearance(robot, q, spheres) >= MARGIN:
            found.append(q.copy())
            if len(found) >= 4:
                break
    return found


def plan_leg(robot, start: np.ndarray, goals: list[np.ndarray], spheres: np.ndarray, lo: np.ndarray, hi: np.ndarray,
             budget: float, seed: int) -> np.ndarray | None:
    """RRT-Connect from ``start`` to any of ``goals`` within ``budget`` seconds: the goal state
    reached, or None."""
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(int(seed) % (2**31 - 1) + 1)
    dim = len(start)
    space = ob.RealVectorStateSpace(dim)
    bounds = ob.RealVectorBounds(dim)
    for k in range(dim):
        bounds.setLow(k, float(lo[k]))
        bounds.setHigh(k, float(hi[k]))
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)

    class Valid(ob.StateValidityChecker):
        def isValid(self, s) -> bool:  # noqa: N802 - OMPL's name
            q = np.array([s[k] for k in range(dim)])
            return _clearance(robot, q, spheres) >= MARGIN

    checker = Valid(si)
    si.setStateValidityChecker(checker)
    si.setStateValidityCheckingResolution(RESOLUTION)
    si.setup()
    pdef = ob.ProblemDefinition(si)
    st = space.allocState()
    for k in range(dim):
        st[k] = float(start[k])
    pdef.addStartState(st)
    goal = ob.GoalStates(si)
    for g in goals:
        gs = space.allocState()
        for k in range(dim):
            gs[k] = float(g[k])
        goal.addState(gs)
    pdef.setGoal(goal)
    planner = og.RRTConnect(si)
    planner.setProblemDefinition(pdef)
    planner.setup()
    status = planner.solve(float(budget))
    if not pdef.hasExactSolution() or "Exact" not in str(status):
        return None
    path = pdef.getSolutionPath()
    last = path.getState(path.getStateCount() - 1)
    return np.array([last[k] for k in range(dim)])


def verdict(case: dict[str, Any], budget: float = 1.0, seed: int = 0, world: str = "true") -> dict[str, Any]:
    """The oracle's verdict on a case dict: ``{"feasible": True | False | None, "reason": str}``,
    judged against the true spheres (``world="true"``) or as the obstacle sensor reports them
    (``world="sensed"``, see the module's docstring)."""
    if world not in ("true", "sensed"):
        raise ValueError(f"world: expected 'true' or 'sensed', got {world!r}")
    spheres = _static_spheres(case)
    if spheres is None:
        return {"feasible": None, "reason": "moving obstacles or shapes"}
    if world == "sensed":
        sensed = sensed_spheres(case)
        spheres = spheres if sensed is None else sensed
    robot = _robot(case)
    limits = np.asarray(robot.tendon_limits, dtype=float).reshape(-1, 2)
    lo, hi = limits[:, 0] + BAND, limits[:, 1] - BAND
    start = np.asarray((case.get("initial") or {}).get("q") or np.zeros(robot.n_tendons), dtype=float)
    if _clearance(robot, start, spheres) < MARGIN:
        return {"feasible": False, "reason": "start within the margin"}
    tolerance = float(case.get("goal_tolerance", 0.005))
    rng = np.random.default_rng(seed)
    q = start
    for k, g in enumerate(case.get("goals", [])):
        if "position" not in g:
            continue
        goals = goal_states(robot, np.asarray(g["position"], dtype=float), tolerance, spheres, rng, lo, hi)
        if not goals:
            return {"feasible": False, "reason": f"goal {k}: no valid goal state found"}
        reached = plan_leg(robot, q, goals, spheres, lo, hi, budget, seed + k)
        if reached is None:
            return {"feasible": False, "reason": f"goal {k}: no path within {budget:g} s"}
        q = reached
    return {"feasible": True, "reason": "path found"}
