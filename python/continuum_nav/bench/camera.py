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

#: The camera families, in report order.
CAMERA_FAMILIES: tuple[str, ...] = ("depth-camera",)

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


def camera_pose(rng: np.random.Generator, target: np.ndarray, scale: float = 1.0) -> dict[str, Any]:
    """``position``, ``look_at`` and ``up`` of a camera :data:`VIEW_DISTANCE` (times ``scale``, the
    robot's) from ``target`` (3,) [m], at a random azimuth, 20 deg above the horizontal."""
    a = float(rng.uniform(0.0, 2.0 * np.pi))
    e = np.deg2rad(20.0)
    d = np.array([np.cos(a) * np.cos(e), np.sin(a) * np.cos(e), np.sin(e)])
    return {"position": _vec(target + (VIEW_DISTANCE * scale) * d), "look_at": _vec(target), "up": [0.0, 0.0, 1.0]}


def _case(seed: int, i: int, rng: np.random.Generator, body: _Body, spec: dict[str, Any]) -> dict[str, Any]:
    family = CAMERA_FAMILIES[0]
    q0 = np.zeros(3 * body.n)
    qg, g, dist = _sample_goal(rng, body, q0)
    duration = float(np.clip(round(8.0 + 1.5 * (dist / body.scale) / 0.03), 10.0, 16.0)) * body.gap_scale
    obs = []
    for _ in range(int(rng.integers(2, 5))):
        r = _radius(rng, body.scale)
        q = (1 - (s := rng.uniform(0.2, 1.0))) * q0 + s * qg
        obs.append(_static(_near_body(rng, body, q, (0.5, float(body.n)), GAP, r), r))
    if not _line_clear(body, q0, qg, obs, np.zeros(1)):
        raise _Reject
    centres = np.array([o["center"] for o in obs], dtype=float)
    target = np.mean(np.vstack([centres, body.tip(q0), g]), axis=0)
    sensor = {"camera": {**camera_pose(rng, target, body.scale), **CAMERA}}
    text = f"{len(obs)} static spheres seen only by a depth camera (occlusion included)"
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
            return _case(seed, i, rng, body, spec)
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


def without_camera(case: dict[str, Any]) -> dict[str, Any]:
    """The same case with the default whole-sphere obstacle sensor instead of the camera (every
    sphere within range seen whole: the oracle baseline)."""
    sensor = {k: v for k, v in case["sensor"].items() if k != "camera"}
    return {**case, "sensor": sensor}


for _name in CAMERA_FAMILIES:
    register(sized_family(_name, "camera", generate_camera, camera_case,
                          "the camera family sizes its own runs (hold after reaching)"))
