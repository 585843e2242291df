"""The independent families (issue #23, generality): cases drawn by generators that share no tuning
with the chapter's families (:mod:`.families`) or the hard ones (:mod:`.hard`), for robots the
project was never tuned on, judged by the feasibility oracle (:mod:`.oracle`) rather than made
feasible by construction.

Every case draws its own robot (:func:`draw_robot`): 2-6 segments (uniform), each of length
0.05-0.2 m, body radius 6-16 mm (tapering toward the tip), tendon offset 45-90 % of the radius,
tendon limits from a single-tendon bend of 0.5-1.3 rad (``tendon_max = 1.5 d theta``, each side
60-100 % of it, so the limits are asymmetric; at most 30 % of the length) and a tendon rate limit
of 10-30 % of the length per second. The start is a tendon state drawn within 30 % of the limits,
given to the estimator as its initial estimate (``initial.q_estimate``); the goal is the tip of a drawn goal tendon state (so the goal is reachable without obstacles) at
least 15 % of the robot's length (and 3 cm) from the start tip. Obstacles: spheres of radius
5-40 mm (absolute, whatever the robot). Every case keeps the start configuration and the goal
configuration clear of every sphere, at every time of the run, by :data:`CLEAR_MARGIN` (the
oracle's margin plus 1 mm, on the Rust clearance, continuous backbone); nothing else is promised:
a case may be infeasible, and the oracle says which it could solve.

Families (:data:`INDEPENDENT_FAMILIES`):

``random-robots``
    1-8 static spheres near the body on the straight tendon-space way from the start to the goal
    (from 20 mm inside the way's body surface to 30 mm beside it), whole spheres sensed.
``random-clouds``
    as ``random-robots``, the spheres sensed as 24-96 sampled surface points each.
``near-base``
    1-4 static spheres next to the first segment (body coordinate 0.1-1.0) on the way.
``near-limits``
    every segment's goal tendon state has one tendon within 1-4 % of the tendon range from a
    limit (upper or lower); 1-6 static spheres near the way.
``long-hold``
    0-3 static spheres near the way, then a 60 s hold of the goal while 1-3 spheres pass the goal
    configuration's body at 5-30 mm/s, 8-40 mm beside it (the goal configuration stays clear: a
    still robot is safe, and a navigator that gives way must come back); the run does not stop at
    the goal, and succeeds when the tip is within the tolerance at the end and nothing touched.

Case ``i`` of seed ``s`` draws from ``case_rng(family, s, i)`` (:mod:`.sampling`) only, so its id
``<family>-<s>-<i>`` replays it. The table's seed (:data:`TABLE_SEED`) is used by no test and no
tuning run. Units are SI (m, s).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core
from .._core import Scenario
from .geometry import _Body, _perpendicular, _static, _vec
from .oracle import MARGIN
from .registry import register, sized_family
from .sampling import GenerationError, case_dict, case_rng

__all__ = ["CLEAR_MARGIN", "INDEPENDENT_FAMILIES", "TABLE_SEED", "draw_robot", "generate_independent", "independent_case"]

#: The independent families, in report order.
INDEPENDENT_FAMILIES: tuple[str, ...] = ("random-robots", "random-clouds", "near-base", "near-limits", "long-hold")

#: The seed of benches/independent_table.py: no test and no tuning run uses it.
TABLE_SEED = 777001

CLEAR_MARGIN = MARGIN + 0.001  #: least clearance of the start and goal configurations [m]
SEGMENTS = (2, 6)  #: segment count, inclusive
LENGTH = (0.05, 0.2)  #: segment length [m]
RADIUS = (0.006, 0.016)  #: body radius [m]
OFFSET = (0.45, 0.9)  #: tendon offset, a fraction of the segment's radius
BEND = (0.5, 1.3)  #: bend [rad] of a single tendon at its limit: tendon_max = 1.5 d bend
LIMIT_SIDE = (0.6, 1.0)  #: each limit, a fraction of that
RATE = (0.1, 0.3)  #: tendon rate limit, a fraction of the length per second
START_FRACTION = 0.3  #: the start within this fraction of the limits
GOAL_FRACTION = 0.85  #: the goal tendon state within this fraction of the limits
SPHERE = (0.005, 0.04)  #: sphere radius [m]
GAP = (-0.02, 0.03)  #: sphere surface to the way's body surface [m] (negative: in the way)
NOMINAL_TIP_SPEED = 0.02  #: the run time's budget per metre of tip travel [s/m] is its inverse
HOLD = 1.0  #: static families: the run ends this long after the goal is reached [s]
LONG_HOLD = 60.0  #: long-hold: the goal is held this long after the travel budget [s]
PASS_SPEED = (0.005, 0.03)  #: long-hold: passing sphere speed [m/s]
PASS_GAP = (0.008, 0.04)  #: long-hold: passing sphere surface to the goal body surface [m]
ATTEMPTS = 200  #: draws of a case before giving up
_PLACEHOLDER_GOALS = [{"position": [0.0, 0.0, 1.0]}]


class _Reject(Exception):
    """This draw does not make a valid case; draw again."""


def draw_robot(rng: np.random.Generator) -> dict[str, Any]:
    """A ``[robot]`` table with ``segment`` tables (base first), drawn as the module says."""
    n = int(rng.integers(SEGMENTS[0], SEGMENTS[1] + 1))
    radii = np.sort(rng.uniform(*RADIUS, size=n))[::-1]  # thickest at the base
    segments = []
    for k in range(n):
        length = float(rng.uniform(*LENGTH))
        r = float(radii[k])
        d = float(rng.uniform(*OFFSET)) * r
        q_max = min(1.5 * d * float(rng.uniform(*BEND)), 0.3 * length)
        segments.append({
            "length": round(length, 6),
            "tendon_offset": round(d, 6),
            "radius": round(r, 6),
            "tendon_min": round(-q_max * float(rng.uniform(*LIMIT_SIDE)), 6),
            "tendon_max": round(q_max * float(rng.uniform(*LIMIT_SIDE)), 6),
            "rate_max": round(float(rng.uniform(*RATE)) * length, 6),
        })
    return {"segment": segments}


def _clearance(body: _Body, q: np.ndarray, spheres: np.ndarray) -> np.ndarray:
    """Least clearance [m] of q (3N,) or (T, 3N) to spheres (K, 4) (the oracle's: refined)."""
    if len(spheres) == 0:
        return np.full(np.shape(q)[:-1], np.inf)
    return np.asarray(_core.clearance(body.robot, q, spheres), dtype=float)


def _clear(body: _Body, q: np.ndarray, obstacles: list[dict[str, Any]], times: np.ndarray) -> bool:
    """Whether configuration q clears every obstacle by :data:`CLEAR_MARGIN` at every time."""
    if not obstacles:
        return True
    rows = np.asarray(_core.spheres_at(obstacles, times), dtype=float).reshape(-1, 4)
    return float(_clearance(body, q, rows)) >= CLEAR_MARGIN


def _near_way(rng: np.random.Generator, body: _Body, q0: np.ndarray, qg: np.ndarray, sigma: tuple[float, float]) -> dict[str, Any]:
    """A static sphere beside the body of a configuration on the straight way q0 -> qg."""
    u = float(rng.uniform(0.1, 0.9))
    q = (1.0 - u) * q0 + u * qg
    s = float(rng.uniform(*sigma))
    p = body.point(q, s)
    normal = _perpendicular(rng, np.asarray(body.robot.tangent(q, s), dtype=float))
    r = float(rng.uniform(*SPHERE))
    radius = float(np.asarray(body.robot.radii, dtype=float)[min(int(s), body.n - 1)])
    return _static(p + normal * (radius + r + float(rng.uniform(*GAP))), r)


def _add_static(rng, body, q0, qg, k: int, sigma: tuple[float, float], times: np.ndarray) -> list[dict[str, Any]]:
    """Up to k spheres near the way, each kept only when the start and goal stay clear."""
    obstacles: list[dict[str, Any]] = []
    for _ in range(k):
        for _attempt in range(40):
            ob = _near_way(rng, body, q0, qg, sigma)
            if _clear(body, q0, obstacles + [ob], times[:1]) and _clear(body, qg, obstacles + [ob], times):
                obstacles.append(ob)
                break
    return obstacles


def _near_limits(rng: np.random.Generator, body: _Body) -> np.ndarray:
    """A goal tendon state with one tendon per segment within 1-4 % of the range from a limit."""
    q = rng.uniform(GOAL_FRACTION * body.lo, GOAL_FRACTION * body.hi)
    span = body.hi - body.lo
    for seg in range(body.n):
        j = 3 * seg + int(rng.integers(0, 3))
        inset = float(rng.uniform(0.01, 0.04)) * span[j]
        q[j] = body.hi[j] - inset if rng.random() < 0.5 else body.lo[j] + inset
    return q


def _travel_time(rates: np.ndarray, q0: np.ndarray, qg: np.ndarray, dist: float) -> float:
    """The run's budget [s] to reach the goal: tip travel at the nominal speed or the slowest
    tendon at its rate limit (``rates`` (3N,) [m/s]), whichever is longer, doubled, plus 6 s (estimation, settling)."""
    tendons = float(np.max(np.abs(qg - q0) / rates))
    return float(np.clip(round(6.0 + 2.0 * max(dist / NOMINAL_TIP_SPEED, tendons), 1), 12.0, 60.0))


def _passing(rng: np.random.Generator, body: _Body, qg: np.ndarray, t0: float) -> dict[str, Any]:
    """A sphere that passes the goal configuration's body once, starting after t0 [s]."""
    s = float(rng.uniform(0.5, body.n))
    p = body.point(qg, s)
    tangent = np.asarray(body.robot.tangent(qg, s), dtype=float)
    d = _perpendicular(rng, tangent)
    off = np.cross(tangent, d)
    r = float(rng.uniform(*SPHERE))
    radius = float(np.asarray(body.robot.radii, dtype=float)[min(int(s), body.n - 1)])
    side = p + off * (radius + r + float(rng.uniform(*PASS_GAP))) * (1.0 if rng.random() < 0.5 else -1.0)
    reach = float(rng.uniform(0.08, 0.2))
    speed = float(rng.uniform(*PASS_SPEED))
    return {"center": _vec(side - d * reach), "radius": round(r, 6), "waypoints": [_vec(side + d * reach)],
            "speed": round(speed, 6), "path": "once", "start": round(t0 + float(rng.uniform(0.0, 0.6 * LONG_HOLD)), 3)}


def _draw(family: str, seed: int, i: int, rng: np.random.Generator) -> dict[str, Any]:
    spec = draw_robot(rng)
    body = _Body(Scenario.from_dict({"robot": spec, "goals": _PLACEHOLDER_GOALS}).robot())
    q0 = np.round(rng.uniform(START_FRACTION * body.lo, START_FRACTION * body.hi), 6)
    qg = _near_limits(rng, body) if family == "near-limits" else rng.uniform(GOAL_FRACTION * body.lo, GOAL_FRACTION * body.hi)
    qg = np.round(qg, 6)
    length = float(np.sum(np.asarray(body.robot.lengths, dtype=float)))
    dist = float(np.linalg.norm(body.tip(qg) - body.tip(q0)))
    if dist < max(0.15 * length, 0.03):
        raise _Reject
    rates = np.repeat(np.asarray([seg["rate_max"] for seg in spec["segment"]], dtype=float), 3)
    travel = _travel_time(rates, q0, qg, dist)
    sensor: dict[str, Any] = {}
    goal: dict[str, Any] = {"position": _vec(body.tip(qg))}
    if family == "long-hold":
        duration = travel + LONG_HOLD
        times = np.linspace(0.0, duration, int(duration * 4) + 1)
        static = _add_static(rng, body, q0, qg, int(rng.integers(0, 4)), (0.3, float(body.n)), times[:1])
        moving: list[dict[str, Any]] = []
        for _ in range(int(rng.integers(1, 4))):
            for _attempt in range(40):
                ob = _passing(rng, body, qg, travel)
                # the start (while it waits) and the goal configuration (all the time) stay clear
                if _clear(body, qg, [ob], times) and _clear(body, q0, [ob], times[:1]):
                    moving.append(ob)
                    break
        if not moving:
            raise _Reject
        obstacles = static + moving
        text = f"{len(static)} static and {len(moving)} passing spheres, the goal held {LONG_HOLD:.0f} s"
    else:
        goal["hold"] = HOLD
        duration = travel + HOLD
        times = np.zeros(1)
        if family == "near-base":
            k, sigma = int(rng.integers(1, 5)), (0.1, 1.0)
        elif family == "near-limits":
            k, sigma = int(rng.integers(1, 7)), (0.3, float(body.n))
        else:
            k, sigma = int(rng.integers(1, 9)), (0.3, float(body.n))
        obstacles = _add_static(rng, body, q0, qg, k, sigma, times)
        if not obstacles:
            raise _Reject
        text = f"{len(obstacles)} static sphere(s) near the way"
        if family == "random-clouds":
            sensor = {"obstacle_model": "points", "points_per_obstacle": int(rng.integers(24, 97))}
            text += f", seen as {sensor['points_per_obstacle']} points each"
    text = f"{body.n} random segments (total {length:.3f} m), " + text
    case = case_dict(family, seed, i, rng, text, round(duration, 3), spec, q0, sensor, [goal], obstacles)
    # The robot knows where it starts (as every family's straight start is known): without this the
    # estimate starts straight while the body is bent, and safe mode backs the dead-reckoned straight
    # body away from spheres, driving the true one into them before the estimate has converged.
    case["initial"]["q_estimate"] = list(case["initial"]["q"])
    if family == "long-hold":
        case["stop_at_goal"] = False
    Scenario.from_dict(case)  # valid (raises ValueError naming the key otherwise)
    return case


def independent_case(family: str, seed: int, i: int) -> dict[str, Any]:
    """Case ``i`` of an independent family for ``seed`` (a plain scenario dict).

    Raises:
        ValueError: an unknown family.
        GenerationError: no valid case within :data:`ATTEMPTS` draws.
    """
    if family not in INDEPENDENT_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(INDEPENDENT_FAMILIES)}")
    rng = case_rng(family, seed, i)
    for _attempt in range(ATTEMPTS):
        try:
            return _draw(family, seed, i, rng)
        except _Reject:
            continue
    raise GenerationError(f"family {family!r}, seed {seed}, case {i}: no valid case after {ATTEMPTS} draws")


def generate_independent(family: str, n: int, seed: int = 0, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``n`` cases of an independent family (case i depends only on (family, seed, i)).

    Raises:
        ValueError: an unknown family, or a ``robot`` (each case draws its own).
    """
    if robot is not None:
        raise ValueError(f"robot: family {family!r}: {FIXED_ROBOT}")
    return [independent_case(family, seed, i) for i in range(int(n))]


#: Why the families refuse ``--robot``.
FIXED_ROBOT = "the independent families draw a robot per case; leave them out with --robot"

for _name in INDEPENDENT_FAMILIES:
    register(sized_family(_name, "independent", generate_independent, independent_case,
                          "the independent families size their own runs", FIXED_ROBOT))
