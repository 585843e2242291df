"""Seeded scenario families for the benchmark suite.

Every case is a plain scenario dict (the keys of the TOML scenario files) that
:meth:`continuum_nav.Scenario.from_dict` accepts, checked valid before it is returned:

* the goal is reachable without obstacles: it is the tip position ``robot.tips(q_goal)[-1]`` of a
  random tendon state ``q_goal`` inside the tendon limits;
* the start configuration (straight, ``q = 0``) and the goal configuration ``q_goal`` are free of
  every sphere by a margin (body clearance on ``robot.backbone`` minus the body radius): the start
  against the spheres' positions during the first seconds (while the estimator converges and the
  robot does not move yet), the goal against the spheres' final positions.

Case ``i`` of ``generate(family, n, seed)`` draws from its own ``numpy.random.Generator(PCG64(...))``
seeded by ``(seed, family, i)``, so it is the same whatever ``n``. Units are SI (m, s).

Families (see :data:`FAMILIES`):

``static-clutter``
    1-6 static spheres near the straight tip path from start to goal or near the body along the
    tendon-space interpolation from start to goal (some sit in the way of the naive path).
``moving``
    1-2 spheres crossing near the body at 0.5-3 cm/s (``waypoints`` + ``speed``), timed to pass
    where the body is expected to be.
``head-on``
    one sphere driven straight at a body point (1-3 cm/s) and on through it.
``narrow-passage``
    two static spheres on either side of the body's path, leaving a surface gap of the body
    diameter plus 4-20 mm that the body must pass through.
``trap``
    the goal behind a sphere that sits on the straight line from the start tip to the goal:
    the local-minimum case of potential fields.
``point-cloud``
    as ``static-clutter``, but the obstacle sensor reports only sampled surface points
    (``sensor.obstacle_model = "points"``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from .. import _core
from .geometry import _Body, _perpendicular, _static, _tangent, _unit, _vec
from .registry import Family, register
from .robots import case_body
from .sampling import (  # noqa: F401 - DT, GOAL_TOLERANCE and RADIUS_RANGE: the families' constants, read here too
    DT,
    GOAL_TOLERANCE,
    MAX_ATTEMPTS,
    RADIUS_RANGE,
    GenerationError,
    _radius,
    _sample_goal,
    case_dict,
    case_rng,
)

#: The family names, in the order ``--family all`` runs them.
FAMILIES: tuple[str, ...] = (
    "static-clutter",
    "moving",
    "head-on",
    "narrow-passage",
    "trap",
    "point-cloud",
)

#: The robot of every case: the chapter's default (3 segments of 0.1 m, d = 10 mm, body radius 12 mm).
ROBOT_SPEC: dict[str, Any] = {"segments": 3, "length": 0.1, "tendon_offset": 0.01, "radius": 0.012}

START_MARGIN = 0.01  #: least start-configuration clearance [m]
GOAL_MARGIN = 0.008  #: least goal-configuration clearance [m]
SETTLE_TIME = 2.0  #: the start configuration must stay clear of moving spheres this long [s]
TIP_SPEED = 0.03  #: the navigator's default largest attractive tip speed [m/s] (for timing)


@dataclass(frozen=True)
class Case:
    """One generated case.

    Attributes:
        family: the family name.
        index: ``i`` of ``generate(family, n, seed)``.
        scenario: the plain scenario dict (what :func:`generate` returns).
        q_goal: (3N,) the tendon state [m] whose tip position is the goal (within the limits).
        q_start: (3N,) the initial true tendon state [m].
    """

    family: str
    index: int
    scenario: dict[str, Any]
    q_goal: np.ndarray = field(repr=False)
    q_start: np.ndarray = field(repr=False)


# ----------------------------------------------------------------------------------- geometry


def _robot():
    return _core.Robot.uniform(**ROBOT_SPEC)


def _case_body(robot_spec: dict[str, Any] | None) -> tuple[dict[str, Any], _Body]:
    """(robot table, body) of the cases: :data:`ROBOT_SPEC` or the given ``[robot]`` table."""
    return case_body(robot_spec, ROBOT_SPEC)


# ------------------------------------------------------------------------------ case helpers


@dataclass
class _Draft:
    """What a family builder produces before validation."""

    q_start: np.ndarray
    q_goal: np.ndarray
    goal: np.ndarray
    obstacles: list[dict[str, Any]]
    duration: float
    description: str
    sensor: dict[str, Any] = field(default_factory=dict)


def _time_scale(body: _Body) -> float:
    """Run times grow with the robot (the navigator's tip speed cap does not), never shrink."""
    return body.gap_scale


def _travel_time(distance: float, body: _Body) -> float:
    """Rough time [s] for the tip to travel ``distance`` [m]: estimator convergence + approach."""
    return (1.5 + distance / body.scale / TIP_SPEED + 1.5) * _time_scale(body)


def _duration(distance: float, body: _Body, extra: float = 0.0) -> float:
    """Simulated time [s], 8-15 s on the default robot, from the start-goal tip distance [m]."""
    return float(np.clip(round(5.0 + 1.5 * (distance / body.scale) / TIP_SPEED + extra), 8.0, 15.0)) * _time_scale(body)


def _interp(q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
    return (1.0 - u) * q0 + u * q1


def _spheres_at(obstacles: list[dict[str, Any]], t: float) -> np.ndarray:
    """(K, 4) spheres (x, y, z, r) at time t [s] (the core's obstacle motion)."""
    return np.asarray(_core.spheres_at(obstacles, [t]), dtype=float)[0]


def _start_clear(body: _Body, q_start: np.ndarray, obstacles: list[dict[str, Any]], margin: float = START_MARGIN) -> bool:
    for t in np.linspace(0.0, SETTLE_TIME, 9):
        if body.clearance(q_start, _spheres_at(obstacles, float(t))) < margin * body.gap_scale:
            return False
    return True


def _goal_clear(body: _Body, q_goal: np.ndarray, obstacles: list[dict[str, Any]], t_end: float) -> bool:
    return body.clearance(q_goal, _spheres_at(obstacles, t_end)) >= GOAL_MARGIN * body.gap_scale


def _fits(body: _Body, draft_q0: np.ndarray, q_goal: np.ndarray, obstacles: list[dict[str, Any]], t_end: float) -> bool:
    return _start_clear(body, draft_q0, obstacles) and _goal_clear(body, q_goal, obstacles, t_end)


# ----------------------------------------------------------------------------------- families


def _clutter_sphere(rng: np.random.Generator, body: _Body, q0: np.ndarray, qg: np.ndarray) -> dict[str, Any]:
    """One sphere near the straight tip path or near the body along the interpolated path."""
    r = _radius(rng, body.scale)
    u = float(rng.uniform(0.15, 0.85))
    gap = float(rng.uniform(-0.015 * body.scale, 0.02 * body.scale))  # negative: in the way of the naive path
    if rng.random() < 0.5:
        a, b = body.tip(q0), body.tip(qg)
        p = _interp(a, b, u)
        n = _perpendicular(rng, b - a)
    else:
        q = _interp(q0, qg, u)
        sigma = float(rng.uniform(1.0, body.n))
        p = body.point(q, sigma)
        n = _perpendicular(rng, _tangent(body, q, sigma))
    return _static(p + n * (r + body.body_radius + gap), r)


def _build_clutter(rng: np.random.Generator, body: _Body, points: bool) -> _Draft:
    q0 = np.zeros(body.lo.shape)
    qg, goal, dist = _sample_goal(rng, body, q0)
    k = int(rng.integers(1, 7))
    duration = _duration(dist, body, extra=1.0 + 0.5 * k)
    obstacles: list[dict[str, Any]] = []
    for _ in range(k):
        for _attempt in range(60):
            ob = _clutter_sphere(rng, body, q0, qg)
            if _fits(body, q0, qg, obstacles + [ob], duration):
                obstacles.append(ob)
                break
    if not obstacles:
        raise _Retry
    k = len(obstacles)
    text = f"{k} static sphere{'s' if k > 1 else ''}" + (" seen as sampled surface points" if points else "")
    sensor = {"obstacle_model": "points", "points_per_obstacle": 64} if points else {}
    return _Draft(q0, qg, goal, obstacles, duration, text, sensor)


def _crossing(
    rng: np.random.Generator,
    body: _Body,
    q0: np.ndarray,
    qg: np.ndarray,
    dist: float,
    duration: float,
    speed: tuple[float, float],
    miss: bool,
) -> dict[str, Any]:
    """A sphere moving in a straight line that passes a predicted body point at time t_c."""
    r = _radius(rng, body.scale)
    v = float(rng.uniform(speed[0] * body.scale, speed[1] * body.scale))
    t_c = float(rng.uniform(2.5, max(3.0, 0.7 * duration)))
    u = float(np.clip((t_c - 1.5) / max(_travel_time(dist, body) - 1.5, 1e-6), 0.0, 1.0))
    q = _interp(q0, qg, u)
    sigma = float(rng.uniform(1.5, body.n))
    p = body.point(q, sigma)
    tangent = _tangent(body, q, sigma)
    d = _perpendicular(rng, tangent)
    if miss:  # pass beside the body point, up to a little beyond touching
        off = _perpendicular(rng, d)
        off = _unit(off - d * float(d @ off))
        p = p + off * float(rng.uniform(0.0, r + body.body_radius + 0.01 * body.gap_scale))
    approach = float(rng.uniform(0.05 * body.scale, 0.1 * body.scale))  # distance travelled before the crossing [m]
    approach = min(approach, v * t_c)
    start = t_c - approach / v  # waits still until then
    center = p - d * approach
    end = p + d * max(v * (duration - t_c) + 0.02 * body.scale, 0.05 * body.scale)
    return {
        "center": _vec(center),
        "radius": round(r, 6),
        "waypoints": [_vec(end)],
        "speed": round(v, 6),
        "path": "once",
        "start": round(max(0.0, start), 6),
    }


def _build_moving(rng: np.random.Generator, body: _Body) -> _Draft:
    q0 = np.zeros(body.lo.shape)
    qg, goal, dist = _sample_goal(rng, body, q0)
    duration = _duration(dist, body, extra=2.0)
    k = int(rng.integers(1, 3))
    obstacles: list[dict[str, Any]] = []
    for _ in range(k):
        for _attempt in range(60):
            ob = _crossing(rng, body, q0, qg, dist, duration, (0.005, 0.03), miss=True)
            if _fits(body, q0, qg, obstacles + [ob], duration):
                obstacles.append(ob)
                break
    if not obstacles:
        raise _Retry
    speeds = ", ".join(f"{100 * o['speed']:.1f}" for o in obstacles)
    return _Draft(q0, qg, goal, obstacles, duration, f"{len(obstacles)} sphere(s) crossing near the body at {speeds} cm/s")


def _build_head_on(rng: np.random.Generator, body: _Body) -> _Draft:
    q0 = np.zeros(body.lo.shape)
    qg, goal, dist = _sample_goal(rng, body, q0)
    duration = _duration(dist, body, extra=3.0)
    for _attempt in range(60):
        ob = _crossing(rng, body, q0, qg, dist, duration, (0.01, 0.03), miss=False)
        if _fits(body, q0, qg, [ob], duration):
            return _Draft(q0, qg, goal, [ob], duration, f"a sphere driven at the body at {100 * ob['speed']:.1f} cm/s")
    raise _Retry


def _build_narrow(rng: np.random.Generator, body: _Body) -> _Draft:
    q0 = np.zeros(body.lo.shape)
    qg, goal, dist = _sample_goal(rng, body, q0, dist=(0.07, 0.15))
    duration = _duration(dist, body, extra=3.0)
    for _attempt in range(60):
        u = float(rng.uniform(0.3, 0.7))
        sigma = float(rng.uniform(1.5, body.n - 0.2))
        q = _interp(q0, qg, u)
        p = body.point(q, sigma)
        motion = body.point(_interp(q0, qg, u + 0.02), sigma) - body.point(_interp(q0, qg, u - 0.02), sigma)
        tangent = _tangent(body, q, sigma)
        w = np.cross(motion, tangent)
        if np.linalg.norm(motion) < 1e-4 or np.linalg.norm(w) < 1e-6:
            continue
        w = _unit(w)
        # tilt the gap axis a little about the motion direction
        ang = float(rng.uniform(-0.25, 0.25))
        m = _unit(motion)
        w = _unit(w * np.cos(ang) + np.cross(m, w) * np.sin(ang))
        extra = float(rng.uniform(0.004 * body.gap_scale, 0.02 * body.gap_scale))  # gap beyond the body diameter [m]
        half = body.body_radius + extra / 2.0
        r1, r2 = _radius(rng, body.scale), _radius(rng, body.scale)
        obs = [_static(p + w * (r1 + half), r1), _static(p - w * (r2 + half), r2)]
        if _fits(body, q0, qg, obs, duration):
            gap_mm = 1000 * (2 * body.body_radius + extra)
            return _Draft(q0, qg, goal, obs, duration, f"two spheres with a {gap_mm:.0f} mm gap on the body's path")
    raise _Retry


def _build_trap(rng: np.random.Generator, body: _Body) -> _Draft:
    q0 = np.zeros(body.lo.shape)
    qg, goal, dist = _sample_goal(rng, body, q0, dist=(0.09, 0.16))
    duration = _duration(dist, body, extra=4.0)
    tip0 = body.tip(q0)
    back = _unit(tip0 - goal)
    for _attempt in range(60):
        r = float(rng.uniform(0.025 * body.scale, RADIUS_RANGE[1] * body.scale))
        off = r + body.body_radius + float(rng.uniform(0.008 * body.gap_scale, 0.02 * body.gap_scale))
        if off + r + body.body_radius + START_MARGIN * body.gap_scale > dist:
            continue
        c = goal + back * off
        ob = _static(c, r)
        if _fits(body, q0, qg, [ob], duration):
            return _Draft(q0, qg, goal, [ob], duration, "goal behind a sphere on the straight tip path (local minimum)")
    raise _Retry


class _Retry(Exception):
    """Internal: this draft failed validation, draw again."""


_BUILDERS: dict[str, Callable[[np.random.Generator, _Body], _Draft]] = {
    "static-clutter": lambda rng, body: _build_clutter(rng, body, points=False),
    "moving": _build_moving,
    "head-on": _build_head_on,
    "narrow-passage": _build_narrow,
    "trap": _build_trap,
    "point-cloud": lambda rng, body: _build_clutter(rng, body, points=True),
}


# --------------------------------------------------------------------------------- public API


def _check_args(family: str, n: int, seed: int) -> None:
    if family not in _BUILDERS:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(FAMILIES)}")
    if int(n) < 0:
        raise ValueError(f"n: expected a non-negative number of cases, got {n}")
    if int(seed) < 0:
        raise ValueError(f"seed: expected a non-negative integer, got {seed}")


def make_case(
    family: str,
    seed: int,
    i: int,
    *,
    robot: _core.Robot | None = None,
    duration: float | None = None,
    robot_spec: dict[str, Any] | None = None,
    body: _Body | None = None,
) -> Case:
    """Generates and validates case ``i`` of ``family`` for ``seed``.

    Args:
        family: one of :data:`FAMILIES`.
        seed: non-negative base seed.
        i: case index.
        robot: a ``continuum_nav.Robot`` matching :data:`ROBOT_SPEC` (built when None).
        duration: overrides the simulated time [s] (for quick tests); the obstacles' timing is
            still planned for the family's own duration.
        robot_spec: a ``[robot]`` table to generate the case for instead of :data:`ROBOT_SPEC`
            (goals and obstacles sized to it, see :mod:`continuum_nav.bench.geometry`).
        body: the body of ``robot_spec`` (:func:`continuum_nav.bench.robots.case_body`, which
            also resolves the table), reused across cases.

    Raises:
        GenerationError: when no valid case was found within :data:`MAX_ATTEMPTS` draws.
        ValueError: ``robot_spec`` is not a valid robot table.
    """
    _check_args(family, 1, seed)
    if robot_spec is not None:
        spec, body = (dict(robot_spec), body) if body is not None else _case_body(robot_spec)
    else:
        spec, body = dict(ROBOT_SPEC), _Body(robot if robot is not None else _robot())
    rng = case_rng(family, seed, i)
    builder = _BUILDERS[family]
    last = "no attempt"
    for _attempt in range(MAX_ATTEMPTS):
        try:
            draft = builder(rng, body)
        except (_Retry, GenerationError) as e:
            last = str(e) or "validation failed"
            continue
        case = _finish(family, seed, i, rng, body, draft, duration, spec)
        if case is not None:
            return case
        last = "rounded case failed validation"
    raise GenerationError(
        f"family {family!r}, seed {seed}, case {i}: no valid case after {MAX_ATTEMPTS} attempts ({last})"
    )


def _finish(family: str, seed: int, i: int, rng: np.random.Generator, body: _Body, draft: _Draft, duration: float | None,
            spec: dict[str, Any]):
    """Builds the scenario dict, re-validating after rounding to micrometres."""
    q_goal = np.asarray(draft.q_goal, dtype=float)
    goal = body.tip(q_goal)
    t_end = draft.duration if duration is None else float(duration)
    if not (np.all(q_goal >= body.lo) and np.all(q_goal <= body.hi)):
        return None
    if not _fits(body, draft.q_start, q_goal, draft.obstacles, draft.duration):
        return None
    scenario = case_dict(
        family, seed, i, rng, draft.description, float(t_end), dict(spec), draft.q_start, draft.sensor,
        [{"position": _vec(goal)}], draft.obstacles, navigator={"method": "magnetic"},
    )
    return Case(family=family, index=i, scenario=scenario, q_goal=q_goal, q_start=np.asarray(draft.q_start, dtype=float))


def generate_cases(family: str, n: int, seed: int = 0, *, robot=None, duration: float | None = None,
                   robot_spec: dict[str, Any] | None = None) -> list[Case]:
    """``n`` validated :class:`Case` objects (scenario dict plus the goal tendon state), for
    :data:`ROBOT_SPEC` or the ``[robot]`` table ``robot_spec``.

    Deterministic: the same (family, seed, i, robot) gives the same case whatever ``n``.
    """
    _check_args(family, n, seed)
    if robot_spec is not None:
        spec, body = _case_body(robot_spec)
        return [make_case(family, seed, i, duration=duration, robot_spec=spec, body=body) for i in range(int(n))]
    robot = robot if robot is not None else _robot()
    return [make_case(family, seed, i, robot=robot, duration=duration) for i in range(int(n))]


def clearance(robot, q: np.ndarray, spheres: np.ndarray) -> float:
    """Least body clearance [m] of tendon state q (3N,) against spheres (K, 4) rows (x, y, z, r)."""
    return _Body(robot).clearance(q, spheres)


def _entry(name: str) -> Family:
    """The registry entry of one of the chapter's families."""

    def generate(n: int, seed: int, duration: float | None, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
        return [c.scenario for c in generate_cases(name, n, seed, duration=duration, robot_spec=robot)]

    def case(seed: int, i: int) -> dict[str, Any]:
        return make_case(name, seed, i).scenario

    def cases(n: int, seed: int, robot: dict[str, Any] | None = None) -> list[Case]:
        return generate_cases(name, n, seed, robot_spec=robot)

    return Family(name=name, group="chapter", generate=generate, case=case, cases=cases)


for _name in FAMILIES:
    register(_entry(_name))
