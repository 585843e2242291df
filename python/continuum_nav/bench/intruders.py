"""The safety families (docs/safety.md): one sphere driven straight into a still body, at a speed
within the stated obstacle speed bound, sensed four ways.

The robot starts at a random configuration (each tendon state up to half its limit) and holds its
tip where it is (the goal is the start tip, so the tip task does not move the body); a sphere of
radius 8-20 mm starts 30-50 mm clear of a body point at body coordinate 0.8 to N (away from the
base, where the body cannot retreat), on a random direction normal to the backbone there, and
waits :data:`WAIT` seconds (the estimator converges from its straight initial estimate first: the
guarantee assumes the estimate's error within the margin), then moves at a constant speed of
5-50 mm/s (the default ``[tracker] speed_bound`` is 50 mm/s) along that direction until it would
overlap the still body by 5 mm, then stops. Without avoidance every
case collides (``tests/test_safety_runs.py`` checks a sample); the body has to give way.

``intruder-spheres``: whole spheres (the tracker differences their centres);
``intruder-points``: 64 sampled surface points per sphere (the cloud's motion from successive
frames); ``intruder-noisy``: whole spheres with 1 mm detection noise on the centre;
``intruder-camera``: a fixed depth camera (the one of the ``depth-camera`` family) looking at the
body point from the side the sphere comes from, so that the sphere's near side is seen and the
side facing the body is not (``depth_bound`` 40 mm, the largest sphere's diameter, bounds it).

Outside the assumptions, on purpose (whole spheres): ``intruder-base`` aims at body coordinate
0.1-0.6, where the body cannot retreat at the speed bound; ``intruder-fast`` drives the sphere at
60-100 mm/s, above the speed bound. Their counts say how the guarantee degrades.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .camera import CAMERA, VIEW_DISTANCE
from .geometry import _Body, _vec
from .registry import register, sized_family
from .robots import case_body
from .sampling import case_dict, case_rng

#: The safety families, in report order.
INTRUDER_FAMILIES: tuple[str, ...] = ("intruder-spheres", "intruder-points", "intruder-noisy", "intruder-camera", "intruder-base", "intruder-fast")

#: The families whose cases lie within the guarantee's assumptions (docs/safety.md); the last two
#: lie outside them on purpose: near the base, where the body cannot retreat at the speed bound,
#: and faster than the speed bound.
WITHIN_ASSUMPTIONS: tuple[str, ...] = ("intruder-spheres", "intruder-points", "intruder-noisy", "intruder-camera")

SPEED = (0.005, 0.05)  #: the sphere's speed [m/s] (within the default speed bound)
FAST = (0.06, 0.1)  #: ``intruder-fast``: faster than the speed bound [m/s]
SIGMA_FROM = 0.8  #: the sphere aims at a body coordinate from this to N (the tip)
BASE = (0.1, 0.6)  #: ``intruder-base``: near the base
RADIUS = (0.008, 0.02)  #: the sphere's radius [m] (times the robot's scale)
START_GAP = (0.03, 0.05)  #: its clearance to the body at the start [m]
OVERLAP = 0.005  #: how far it would overlap the still body when it stops [m]
WAIT = 2.0  #: the sphere waits still this long, until the estimate has converged [s]
AFTER = 5.0  #: the run goes on this long after the sphere stops [s] (every run >= 760 ticks)
_ROBOT: dict[str, Any] = {"segments": 3, "length": 0.1, "tendon_offset": 0.01, "radius": 0.012}


def _sensor(family: str, target: np.ndarray, direction: np.ndarray, scale: float) -> dict[str, Any]:
    if family == "intruder-points":
        return {"obstacle_model": "points", "points_per_obstacle": 64}
    if family == "intruder-noisy":
        return {"obstacle_noise": 0.001}
    if family == "intruder-camera":
        # from the sphere's side, 20 deg above its path, looking at the body point
        up = np.array([0.0, 0.0, 1.0])
        side = direction + 0.36 * up
        side /= np.linalg.norm(side)
        pose = {"position": _vec(target + (VIEW_DISTANCE * scale) * side), "look_at": _vec(target), "up": [0.0, 0.0, 1.0]}
        if abs(float(side @ up)) > 0.95:
            pose["up"] = [1.0, 0.0, 0.0]
        # the unseen far side bounded by the stated depth: the largest sphere's diameter
        return {"camera": {**pose, **CAMERA, "depth_bound": round(2 * RADIUS[1] * scale, 6)}}
    return {}


def _case(family: str, seed: int, i: int, rng: np.random.Generator, body: _Body, spec: dict[str, Any]) -> dict[str, Any]:
    q0 = rng.uniform(0.5 * body.lo, 0.5 * body.hi)
    lo, hi = BASE if family == "intruder-base" else (SIGMA_FROM, float(body.n))
    sigma = float(rng.uniform(lo, hi))
    p = body.point(q0, sigma)
    h = 1e-3
    t = body.point(q0, min(sigma + h, float(body.n))) - body.point(q0, max(sigma - h, 0.0))
    t /= np.linalg.norm(t)
    d = rng.normal(size=3)
    d -= (d @ t) * t
    d /= np.linalg.norm(d)
    r = float(rng.uniform(*RADIUS)) * body.scale
    rb = body.body_radius
    gap = float(rng.uniform(*START_GAP)) * body.scale
    speed = float(rng.uniform(*(FAST if family == "intruder-fast" else SPEED)))
    start = p + d * (rb + r + gap)
    stop = p + d * (rb + r - OVERLAP * body.scale)
    travel = float(np.linalg.norm(start - stop))
    duration = round(WAIT + travel / speed + AFTER, 2)
    obstacle = {"center": _vec(start), "radius": round(r, 6), "waypoints": [_vec(stop)], "speed": round(speed, 6), "path": "once", "start": WAIT}
    goals = [{"position": _vec(body.tip(q0))}]
    text = f"a sphere of {1e3 * r:.0f} mm driven into the body at sigma {sigma:.2f} at {1e3 * speed:.0f} mm/s"
    case = case_dict(family, seed, i, rng, text, duration, dict(spec), q0, _sensor(family, p, d, body.scale), goals, [obstacle])
    case["stop_at_goal"] = False
    return case


def intruder_case(family: str, seed: int, i: int, body: _Body | None = None, spec: dict[str, Any] | None = None) -> dict[str, Any]:
    """Case ``i`` of a safety family for ``seed``; ``body`` and ``spec`` default to the family's robot."""
    if family not in INTRUDER_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(INTRUDER_FAMILIES)}")
    if body is None or spec is None:
        spec, body = case_body(None, _ROBOT)
    return _case(family, seed, i, case_rng(family, seed, i), body, spec)


def generate_intruders(family: str, n: int, seed: int = 0, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``n`` cases of a safety family (case i depends only on (family, seed, i, robot)); ``robot``:
    a ``[robot]`` table instead of the default (sizes scaled to it)."""
    if family not in INTRUDER_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(INTRUDER_FAMILIES)}")
    spec, body = case_body(robot, _ROBOT)
    return [intruder_case(family, seed, i, body, spec) for i in range(int(n))]


for _name in INTRUDER_FAMILIES:
    register(sized_family(_name, "safety", generate_intruders, intruder_case, "the safety families size their own runs"))
