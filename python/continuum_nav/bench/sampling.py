"""What the families' case generators share: the per-case random generator, goal sampling,
sphere placement beside the body, the feasibility check along the straight tendon-space line and
the scenario dict of a generated case. Units are SI (m, s).

Every family module (:mod:`.families`, :mod:`.hard`, :mod:`.camera`, :mod:`.faults`) builds on this
module and :mod:`.geometry`, never on another family's module; the families meet only in
:mod:`.registry`.
"""

from __future__ import annotations

import zlib
from typing import Any

import numpy as np

from .. import _core
from .geometry import _Body, _perpendicular, _vec

DT = 0.01  #: tick length [s]
GOAL_TOLERANCE = 0.005  #: tip distance that counts as reached [m]
RADIUS_RANGE = (0.015, 0.04)  #: obstacle radii [m]
MAX_ATTEMPTS = 400  #: rejection-sampling attempts per case before giving up
LINE_MARGIN = 0.006  #: least clearance of the straight tendon-space line to the goal [m]
LINE_POINTS = 24  #: configurations checked on the line
HOLD = 1.0  #: the run goes on this long after the last goal is reached [s]


class GenerationError(RuntimeError):
    """A family could not produce a valid case within :data:`MAX_ATTEMPTS` attempts."""


def _sample_goal(
    rng: np.random.Generator,
    body: _Body,
    q_start: np.ndarray,
    frac: float = 0.6,
    dist: tuple[float, float] = (0.05, 0.14),
) -> tuple[np.ndarray, np.ndarray, float]:
    """A tendon state within ``frac`` of the limits whose tip is ``dist`` [m] (on the default robot;
    times ``body.scale``) from the start tip, and at least 0.08 m (times the scale) above the base.

    Returns (q_goal (3N,), goal (3,), distance [m]).
    """
    tip0 = body.tip(q_start)
    dist = (dist[0] * body.scale, dist[1] * body.scale)
    for _ in range(200):
        q = rng.uniform(body.lo * frac, body.hi * frac)
        g = body.tip(q)
        d = float(np.linalg.norm(g - tip0))
        if dist[0] <= d <= dist[1] and g[2] > 0.08 * body.scale:
            return q, g, d
    raise GenerationError(f"no goal tendon state with tip distance in {dist} m from the start")


def _radius(rng: np.random.Generator, scale: float = 1.0) -> float:
    """An obstacle radius [m] in :data:`RADIUS_RANGE` times ``scale`` (the robot's, :class:`_Body`)."""
    return float(rng.uniform(RADIUS_RANGE[0] * scale, RADIUS_RANGE[1] * scale))


def _line_clear(body: _Body, q0: np.ndarray, qg: np.ndarray, obstacles: list[dict[str, Any]], times: np.ndarray, margin: float = LINE_MARGIN) -> bool:
    """Whether every configuration on the straight line q0 -> qg clears every obstacle by
    ``margin`` (times ``body.gap_scale``) at every one of ``times`` (so any timing along the line
    is collision-free)."""
    margin = margin * body.gap_scale
    if not obstacles:
        return True
    spheres = np.asarray(_core.spheres_at(obstacles, times), dtype=float)  # (T, K, 4)
    rows = spheres.reshape(-1, 4)
    line = np.stack([(1 - s) * q0 + s * qg for s in np.linspace(0.0, 1.0, LINE_POINTS + 1)])
    clearance = np.asarray(_core.clearance(body.robot, line, rows, body.pps, refine=False))
    return bool(np.all(clearance >= margin))


def _near_body(rng: np.random.Generator, body: _Body, q: np.ndarray, sigma_range: tuple[float, float], gap: tuple[float, float], r: float) -> np.ndarray:
    """A sphere centre at ``gap`` [m] (times ``body.gap_scale``) from the body of configuration q,
    beside a random point."""
    sigma = float(rng.uniform(*sigma_range))
    p = body.point(q, sigma)
    tangent = np.asarray(body.robot.tangent(q, sigma), dtype=float)
    n = _perpendicular(rng, tangent)
    return p + n * (r + body.body_radius + float(rng.uniform(gap[0] * body.gap_scale, gap[1] * body.gap_scale)))


def case_rng(family: str, seed: int, i: int) -> np.random.Generator:
    """The generator of case ``i``: PCG64 seeded by (seed, crc32(family), i); independent of n."""
    fam = zlib.crc32(family.encode("utf-8"))
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence([int(seed), fam, int(i)])))


def case_dict(
    family: str,
    seed: int,
    i: int,
    rng: np.random.Generator,
    description: str,
    duration: float,
    robot: dict[str, Any],
    q_start: np.ndarray,
    sensor: dict[str, Any],
    goals: list[dict[str, Any]],
    obstacles: list[dict[str, Any]],
    navigator: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The scenario dict of a generated case (every family's): name ``family-seed-index``, the
    benchmark's timing, tolerance and sensor defaults (``sensor`` overrides them); the noise seed is
    drawn from ``rng``."""
    scenario: dict[str, Any] = {
        "name": f"{family}-{seed}-{i:04d}",
        "description": f"bench {family}: {description}",
        "dt": DT,
        "duration": float(duration),
        "seed": int(rng.integers(0, 2**31 - 1)),
        "goal_tolerance": GOAL_TOLERANCE,
        "stop_at_goal": True,
        "robot": robot,
        "initial": {"q": _vec(q_start)},
        "sensor": {"noise": 1e-3, "obstacle_range": 0.08, "obstacle_model": "spheres", "points_per_obstacle": 64, **sensor},
    }
    if navigator is not None:
        scenario["navigator"] = navigator
    scenario["goals"] = goals
    scenario["obstacles"] = obstacles
    return scenario


