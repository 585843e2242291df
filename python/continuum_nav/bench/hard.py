"""The hard benchmark families: what breaks reactive fields, every case feasible by construction.

Each case has a goal tendon state ``q_goal`` (within 60 % of the tendon limits) such that the
*straight line in tendon space* from the start to ``q_goal`` keeps the whole body at least
:data:`LINE_MARGIN` from every obstacle, at every sampled time of the run (moving obstacles
included); for ``wall`` and ``chord`` the obstacle blocks that line and a two-leg path through a
via tendon state is clear instead. A miss is therefore the navigator's fault, not the case's. The run goes on for
:data:`HOLD` seconds after the (last) goal is reached; a case succeeds when every goal was reached,
the tip is within the tolerance at the end (held), and the body never touched an obstacle.

Families (:data:`HARD_FAMILIES`):

``wall``
    a square patch of small spheres (a wall, seen only as sampled surface points) across the
    chord from the start tip to the goal tip: the tip has to go round its rim.
``pocket``
    the goal between two spheres, each a few millimetres from the goal configuration's body.
``goal-near``
    one sphere within 8-12 mm of the goal configuration's body near the tip.
``chord``
    a sphere on the chord between the start and goal tips (the local minimum of attraction).
``sweep-in``
    the goal is reached first; then a sphere sweeps in toward the body and stops 6-10 mm short
    of it while the goal is held.
``sequence``
    three goals in turn among static spheres (each leg feasible by construction).
``crossing``
    a sphere crossing the workspace at 1-3 cm/s, clear of the line at all times.
``segments-2``, ``segments-4``
    clutter around 2- and 4-segment robots.
"""

from __future__ import annotations

from typing import Any, Callable

import numpy as np

from .geometry import _Body, _perpendicular, _static, _vec
from .registry import register, sized_family
from .robots import case_body
from .sampling import (
    HOLD,
    LINE_MARGIN,
    MAX_ATTEMPTS,
    GenerationError,
    _line_clear,
    _near_body,
    _radius,
    _sample_goal,
    case_dict,
    case_rng,
)

__all__ = ["HARD_FAMILIES", "HOLD", "LINE_MARGIN", "generate_hard", "hard_case"]

#: The hard families, in report order.
HARD_FAMILIES: tuple[str, ...] = (
    "wall",
    "pocket",
    "goal-near",
    "chord",
    "sweep-in",
    "sequence",
    "crossing",
    "segments-2",
    "segments-4",
)

_ROBOTS = {"segments-2": 2, "segments-4": 4}


def _robot_spec(family: str) -> dict[str, Any]:
    return {"segments": _ROBOTS.get(family, 3), "length": 0.1, "tendon_offset": 0.01, "radius": 0.012}


class _Reject(Exception):
    """This draw does not make a feasible case; draw again."""


def _path_clear(body: _Body, path: list[np.ndarray], obstacles: list[dict[str, Any]], times: np.ndarray) -> bool:
    """:func:`_line_clear` for every leg of a piecewise-straight tendon-space path."""
    return all(_line_clear(body, a, b, obstacles, times) for a, b in zip(path[:-1], path[1:]))


#: Families whose obstacle blocks the straight tendon-space line: feasible through a via state.
_VIA = ("wall", "chord")


def _wall(rng, body, q0, qg):
    # The wall covers the chord from the start tip to the goal tip, its rim on one side; the case
    # is feasible through a via configuration (checked by the caller).
    a, b = body.tip(q0), body.tip(qg)
    normal = (b - a) / np.linalg.norm(b - a)
    e1 = _perpendicular(rng, normal)
    e2 = np.cross(normal, e1)
    r, spacing = 0.004 * body.scale, 0.007 * body.scale
    rim = float(rng.uniform(0.004 * body.scale, 0.012 * body.scale))
    c = a + (b - a) * float(rng.uniform(0.4, 0.6))
    rows = int(rng.integers(4, 7))
    cols = int(rng.integers(3, 6))
    obs = [
        _static(c + e1 * (rim - spacing * u) + e2 * (spacing * (v - 0.5 * (cols - 1))), r)
        for u in range(rows)
        for v in range(cols)
    ]
    sensor = {"obstacle_model": "points", "points_per_obstacle": 12}
    return obs, sensor, f"a {rows}x{cols} wall of 4 mm spheres across the chord, seen as points"


def _pocket(rng, body, q0, qg):
    obs = []
    for _ in range(2):
        r = float(rng.uniform(0.012 * body.scale, 0.02 * body.scale))
        obs.append(_static(_near_body(rng, body, qg, (body.n - 0.6, float(body.n)), (0.007, 0.012), r), r))
    return obs, {}, "the goal between two spheres"


def _goal_near(rng, body, q0, qg):
    r = _radius(rng, body.scale)
    return [_static(_near_body(rng, body, qg, (body.n - 0.4, float(body.n)), (0.008, 0.012), r), r)], {}, "a sphere next to the goal"


def _chord(rng, body, q0, qg):
    a, b = body.tip(q0), body.tip(qg)
    r = float(rng.uniform(0.012 * body.scale, 0.025 * body.scale))
    c = a + (b - a) * rng.uniform(0.35, 0.65)
    return [_static(c, r)], {}, "a sphere on the chord from the start tip to the goal"


def _clutter(rng, body, q0, qg):
    obs = []
    for _ in range(int(rng.integers(1, 5))):
        r = _radius(rng, body.scale)
        q = (1 - (s := rng.uniform(0.2, 1.0))) * q0 + s * qg
        obs.append(_static(_near_body(rng, body, q, (0.5, float(body.n)), (0.008, 0.03), r), r))
    return obs, {}, f"{len(obs)} static spheres"


def _crossing(rng, body, q0, qg):
    r = _radius(rng, body.scale)
    start = _near_body(rng, body, 0.5 * (q0 + qg), (1.0, float(body.n)), (0.03 * body.scale / body.gap_scale, 0.06 * body.scale / body.gap_scale), r)
    d = _perpendicular(rng, start - body.tip(q0))
    end = start + d * rng.uniform(0.08 * body.scale, 0.15 * body.scale)
    ob = {"center": _vec(start), "radius": round(r, 6), "waypoints": [_vec(end)], "speed": round(float(rng.uniform(0.01 * body.scale, 0.03 * body.scale)), 6)}
    return [ob], {}, "a sphere crossing the workspace"


_BUILDERS: dict[str, Callable[..., tuple[list[dict[str, Any]], dict[str, Any], str]]] = {
    "wall": _wall,
    "pocket": _pocket,
    "goal-near": _goal_near,
    "chord": _chord,
    "crossing": _crossing,
    "segments-2": _clutter,
    "segments-4": _clutter,
}


def _case(family: str, seed: int, i: int, rng: np.random.Generator, body: _Body, spec: dict[str, Any]) -> dict[str, Any]:
    n3 = 3 * body.n
    q0 = np.zeros(n3)
    goals: list[dict[str, Any]] = []
    if family == "sequence":
        legs, qs, obs = [], [q0], []
        for _ in range(3):
            qg, g, _d = _sample_goal(rng, body, qs[-1], dist=(0.04, 0.1))
            qs.append(qg)
            goals.append({"position": _vec(g), "hold": 0.5})
        obs = _clutter(rng, body, q0, qs[-1])[0]
        legs = list(zip(qs[:-1], qs[1:]))
        duration = (8.0 + 6.0 * len(legs)) * body.gap_scale
        times = np.linspace(0.0, duration, 7)
        if not all(_line_clear(body, a, b, obs, times) for a, b in legs):
            raise _Reject
        text = f"3 goals in turn among {len(obs)} static spheres"
        sensor: dict[str, Any] = {}
        goals[-1]["hold"] = HOLD
    else:
        qg, g, dist = _sample_goal(rng, body, q0)
        duration = float(np.clip(round(8.0 + 1.5 * (dist / body.scale) / 0.03), 10.0, 16.0)) * body.gap_scale
        if family == "sweep-in":
            # The sphere starts moving once the goal is normally reached and stops short of the
            # goal configuration's body; the goal is held throughout.
            r = _radius(rng, body.scale)
            stop = _near_body(rng, body, qg, (0.5, float(body.n)), (0.006, 0.01), r)
            away = stop - body.point(qg, float(body.n) / 2)
            start = stop + away / max(np.linalg.norm(away), 1e-9) * (0.06 * body.scale)
            t_start = float(rng.uniform(5.0 * body.gap_scale, 7.0 * body.gap_scale))
            obs = [{"center": _vec(start), "radius": round(r, 6), "waypoints": [_vec(stop)], "speed": round(float(rng.uniform(0.01 * body.scale, 0.02 * body.scale)), 6), "start": round(t_start, 3)}]
            sensor, text = {}, "a sphere sweeping in on the body while the goal is held"
            goals = [{"position": _vec(g), "hold": duration}]
            duration = t_start + 8.0 * body.gap_scale
            if not _line_clear(body, qg, qg, obs, np.linspace(0.0, duration, 25)):
                raise _Reject
        else:
            obs, sensor, text = _BUILDERS[family](rng, body, q0, qg)
            goals = [{"position": _vec(g), "hold": HOLD}]
        times = np.linspace(0.0, duration, 13)
        if family in _VIA:
            # The obstacle must block the straight line and leave a two-leg path through a via
            # tendon state clear (then the case is feasible, but not for a straight-line planner).
            if _line_clear(body, q0, qg, obs, times):
                raise _Reject
            lo, hi = body.lo * 0.6, body.hi * 0.6
            if not any(_path_clear(body, [q0, rng.uniform(lo, hi), qg], obs, times) for _ in range(30)):
                raise _Reject
        elif not _line_clear(body, q0, qg, obs, times):
            raise _Reject
    return case_dict(family, seed, i, rng, text, duration, dict(spec), q0, sensor, goals, obs)


#: Why a family refuses another robot (``continuum-nav bench --robot``): it is about its own.
FIXED_ROBOT = "the family is about its own robot ({} segments of 0.1 m); leave it out with --robot"


def _robot_body(family: str, robot: dict[str, Any] | None) -> tuple[dict[str, Any], _Body]:
    """(robot table, body) of a hard family's cases: its default or the ``[robot]`` table ``robot``."""
    if robot is not None and family in _ROBOTS:
        raise ValueError(f"family {family!r}: " + FIXED_ROBOT.format(_ROBOTS[family]))
    return case_body(robot, _robot_spec(family))


def generate_hard(family: str, n: int, seed: int = 0, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``n`` feasible cases of a hard family (case i depends only on (family, seed, i, robot)).

    Args:
        robot: a ``[robot]`` table to generate for instead of the family's default (goals and
            obstacles sized to it); the ``segments-N`` families refuse one (ValueError).
    """
    if family not in HARD_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(HARD_FAMILIES)}")
    spec, body = _robot_body(family, robot)
    return [hard_case(family, seed, i, body, spec) for i in range(int(n))]


def hard_case(family: str, seed: int, i: int, body: _Body | None = None, spec: dict[str, Any] | None = None) -> dict[str, Any]:
    """Case ``i`` of a hard family for ``seed`` (what :func:`generate_hard` gives as its i-th);
    ``body`` and its robot table ``spec`` default to the family's robot."""
    if family not in HARD_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(HARD_FAMILIES)}")
    if body is None or spec is None:
        spec, body = _robot_body(family, None)
    rng = case_rng(family, seed, i)
    for _attempt in range(MAX_ATTEMPTS):
        try:
            return _case(family, seed, i, rng, body, spec)
        except (_Reject, GenerationError):
            continue
    raise GenerationError(f"family {family!r}, seed {seed}, case {i}: no feasible case after {MAX_ATTEMPTS} attempts")


for _name in HARD_FAMILIES:
    register(sized_family(_name, "hard", generate_hard, hard_case,
                          "the hard families size their own runs (hold after reaching)",
                          FIXED_ROBOT.format(_ROBOTS[_name]) if _name in _ROBOTS else None))
