"""The ``depth-camera`` benchmark family: a few static spheres between the start and the goal,
sensed only through the simulated depth camera (``[sensor.camera]``), occlusion included.

The navigator sees what a fixed pinhole camera (160 x 120 rays, 1.2 rad (69 deg) horizontal field of view,
0.5 mm range noise, 2 % pixel dropout) sees: one point per pixel on the visible side of each
sphere; the far sides, spheres behind nearer ones and whatever the robot's own tube hides are not
seen until the robot or the view changes. The camera looks at the middle of the scene from 0.3 m
away, from a random azimuth, slightly from above.

Every case is feasible like the hard families' (:mod:`continuum_nav.bench.hard`): the straight
tendon-space line from the start to the goal keeps the body :data:`~continuum_nav.bench.sampling.LINE_MARGIN`
from every sphere, with 2-4 spheres placed 7-15 mm (:data:`GAP`) from the body of configurations on that line. The run
goes on for :data:`~continuum_nav.bench.sampling.HOLD` seconds after the goal is reached.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .geometry import _Body, _static, _vec
from .registry import register, sized_family
from .robots import case_body
from .sampling import (
    HOLD,
    MAX_ATTEMPTS,
    GenerationError,
    _line_clear,
    _near_body,
    _radius,
    _sample_goal,
    case_dict,
    case_rng,
)

#: The camera families, in report order: ``depth-camera`` (a random view), ``camera-hidden``
#: (the camera looks at the body through one sphere, and another sphere lies behind the body),
#: ``camera-moving`` (1-2 spheres moving in on the body of the line at 5-50 mm/s, then
#: stopping :data:`GAP` from it), ``camera-two`` (``depth-camera``'s cases with a second camera
#: in ``[[sensor.cameras]]``, 90-180 deg of azimuth away; fused by the map).
CAMERA_FAMILIES: tuple[str, ...] = ("depth-camera", "camera-hidden", "camera-moving", "camera-two")

SPEED = (0.005, 0.05)  #: speed of the moving-in spheres [m/s] (times the robot's scale)

#: The camera of every case but its pose (keys of ``[sensor.camera]``).
CAMERA: dict[str, Any] = {
    "width": 160,
    "height": 120,
    "horizontal_fov": 1.2,
    "min_range": 0.02,
    "max_range": 1.0,
    "noise": 5e-4,
    "dropout": 0.02,
}

VIEW_DISTANCE = 0.3  #: camera to the middle of the scene [m]
GAP = (0.007, 0.015)  #: each sphere this far from the body of a configuration on the line [m]
_ROBOT: dict[str, Any] = {"segments": 3, "length": 0.1, "tendon_offset": 0.01, "radius": 0.012}


class _Reject(Exception):
    """This draw does not make a feasible case; draw again."""


def camera_pose(rng: np.random.Generator, target: np.ndarray, scale: float = 1.0, azimuth: float | None = None) -> dict[str, Any]:
    """``position``, ``look_at`` and ``up`` of a camera :data:`VIEW_DISTANCE` (times ``scale``, the
    robot's) from ``target`` (3,) [m], at ``azimuth`` [rad] (random when None), 20 deg above the
    horizontal."""
    a = float(rng.uniform(0.0, 2.0 * np.pi)) if azimuth is None else float(azimuth)
    e = np.deg2rad(20.0)
    d = np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
    return {"position": _vec(target + (VIEW_DISTANCE * scale) * d), "look_at": _vec(target), "up": [0.0, 0.0, 1.0]}


def _beside(body: _Body, q: np.ndarray, sigma: float, toward: np.ndarray, gap: float, r: float) -> np.ndarray:
    """A sphere centre ``gap`` [m] from the body of configuration q at ``sigma``, on the side
    of ``toward`` (3,) (its part perpendicular to the backbone)."""
    p = body.point(q, sigma)
    t = np.asarray(body.robot.tangent(q, sigma), dtype=float)
    n = toward - t * float(np.dot(toward, t))
    if np.linalg.norm(n) < 1e-6:
        raise _Reject
    return p + n / np.linalg.norm(n) * (r + body.body_radius + gap)


def _azimuth(v: np.ndarray) -> float:
    return float(np.arctan2(v[1], v[0]))


def _case(family: str, seed: int, i: int, rng: np.random.Generator, body: _Body, spec: dict[str, Any]) -> dict[str, Any]:
    q0 = np.zeros(3 * body.n)
    qg, g, dist = _sample_goal(rng, body, q0)
    duration = float(np.clip(round(8.0 + 1.5 * (dist / body.scale) / 0.03), 10.0, 16.0)) * body.gap_scale
    obs: list[dict[str, Any]] = []
    azimuth: float | None = None
    if family == "camera-hidden":
        # One sphere between the camera and the body (the side the body may touch faces away
        # from the camera), one behind the body (hidden by it), maybe one more anywhere.
        a = float(rng.uniform(0.0, 2.0 * np.pi))
        view = np.array([np.cos(a), np.sin(a), 0.0])
        for side in [view, -view] + ([None] if rng.random() < 0.5 else []):
            r = _radius(rng, body.scale)
            q = (1 - (s := rng.uniform(0.2, 1.0))) * q0 + s * qg
            if side is None:
                centre = _near_body(rng, body, q, (0.5, float(body.n)), GAP, r)
            else:
                gap = float(rng.uniform(GAP[0] * body.gap_scale, GAP[1] * body.gap_scale))
                centre = _beside(body, q, float(rng.uniform(0.5, body.n)), side, gap, r)
            obs.append(_static(centre, r))
        azimuth = a
        text = f"{len(obs)} static spheres, one between the camera and the body, one behind the body"
    elif family == "camera-moving":
        for _ in range(int(rng.integers(1, 3))):
            r = _radius(rng, body.scale)
            q = (1 - (s := rng.uniform(0.2, 1.0))) * q0 + s * qg
            sigma = float(rng.uniform(0.5, body.n))
            stop = _near_body(rng, body, q, (sigma, sigma), GAP, r)
            out = stop - body.point(q, sigma)
            travel = float(rng.uniform(0.03, 0.06)) * body.scale
            start = stop + out / max(float(np.linalg.norm(out)), 1e-9) * travel
            speed = float(rng.uniform(*SPEED)) * body.scale
            obs.append({"center": _vec(start), "radius": round(r, 6), "waypoints": [_vec(stop)], "speed": round(speed, 6),
                        "start": round(float(rng.uniform(0.0, 4.0)), 3)})
        text = f"{len(obs)} spheres moving in on the body at 5-50 mm/s, seen only by a depth camera"
    else:
        for _ in range(int(rng.integers(2, 5))):
            r = _radius(rng, body.scale)
            q = (1 - (s := rng.uniform(0.2, 1.0))) * q0 + s * qg
            obs.append(_static(_near_body(rng, body, q, (0.5, float(body.n)), GAP, r), r))
        text = f"{len(obs)} static spheres seen only by a depth camera (occlusion included)"
    times = np.linspace(0.0, duration, 25) if family == "camera-moving" else np.zeros(1)
    if not _line_clear(body, q0, qg, obs, times):
        raise _Reject
    centres = np.array([o["center"] for o in obs], dtype=float)
    target = np.mean(np.vstack([centres, body.tip(q0), g]), axis=0)
    sensor: dict[str, Any] = {"camera": {**camera_pose(rng, target, body.scale, azimuth), **CAMERA}}
    if family == "camera-two":
        a0 = _azimuth(np.asarray(sensor["camera"]["position"]) - target)
        second = camera_pose(rng, target, body.scale, a0 + float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.5, 1.0)) * np.pi)
        sensor["cameras"] = [{**second, **CAMERA}]
        sensor["map"] = {"enabled": True}
        text += ", and a second camera (fused by the map)"
    goals = [{"position": _vec(g), "hold": HOLD}]
    return case_dict(family, seed, i, rng, text, duration, dict(spec), q0, sensor, goals, obs)


def camera_case(family: str, seed: int, i: int, body: _Body | None = None, spec: dict[str, Any] | None = None) -> dict[str, Any]:
    """Case ``i`` of a camera family for ``seed`` (what :func:`generate_camera` gives as its i-th);
    ``body`` and its robot table ``spec`` default to the family's robot."""
    if family not in CAMERA_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(CAMERA_FAMILIES)}")
    if body is None or spec is None:
        spec, body = case_body(None, _ROBOT)
    rng = case_rng(family, seed, i)
    for _attempt in range(MAX_ATTEMPTS):
        try:
            return _case(family, seed, i, rng, body, spec)
        except (_Reject, GenerationError):
            continue
    raise GenerationError(f"family {family!r}, seed {seed}, case {i}: no feasible case after {MAX_ATTEMPTS} attempts")


def generate_camera(family: str, n: int, seed: int = 0, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``n`` feasible cases of a camera family (case i depends only on (family, seed, i, robot));
    ``robot``: a ``[robot]`` table instead of the default (goals, spheres and camera sized to it)."""
    if family not in CAMERA_FAMILIES:
        raise ValueError(f"unknown family {family!r}; expected one of {', '.join(CAMERA_FAMILIES)}")
    spec, body = case_body(robot, _ROBOT)
    return [camera_case(family, seed, i, body, spec) for i in range(int(n))]


def with_map(case: dict[str, Any], enabled: bool = True) -> dict[str, Any]:
    """The same case with the camera map on (``sensor.map.enabled``) or off (the navigator gets
    the frame's points; a case with a second camera keeps only the first)."""
    sensor = {**case["sensor"], "map": {**case["sensor"].get("map", {}), "enabled": bool(enabled)}}
    if not enabled:
        sensor.pop("cameras", None)
    return {**case, "sensor": sensor}


def without_camera(case: dict[str, Any]) -> dict[str, Any]:
    """The same case with the default whole-sphere obstacle sensor instead of the camera (every
    sphere within range seen whole: the oracle baseline)."""
    sensor = {k: v for k, v in case["sensor"].items() if k not in ("camera", "cameras", "map")}
    return {**case, "sensor": sensor}


for _name in CAMERA_FAMILIES:
    register(sized_family(_name, "camera", generate_camera, camera_case,
                          "the camera family sizes its own runs (hold after reaching)"))
