"""Geometry of the benchmark generators: the body's sampled clearance (the core's world model),
random unit vectors and perpendiculars, backbone tangents, and the rounding of case values.

Sizes relative to the robot: a family is written for its default robot (the chapter's 3 x 0.1 m
arm); on another robot (``continuum-nav bench --robot FILE``) every length a generator draws is
multiplied by :attr:`_Body.scale`, the robot's total length over the default robot's, and every
gap or margin to the body by :attr:`_Body.gap_scale` = max(scale, 1): gaps never shrink below
the default's, since the navigator's safety margin (``navigator.barrier_margin``, 4 mm) does not
shrink with the robot. On the default robot both are exactly 1.0, so its cases are unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import _core

#: Backbone sampling for the clearance checks (points per segment).
POINTS_PER_SEGMENT = 20


def total_length(robot) -> float:
    """Sum of the nominal segment lengths [m] of a ``continuum_nav.Robot``."""
    return float(np.sum(np.asarray(robot.lengths, dtype=float)))


class _Body:
    """Backbone sampling and clearance of one robot (cached per generate() call).

    Args:
        robot: the ``continuum_nav.Robot`` of the cases.
        reference: the family's default robot; ``scale`` is ``total_length(robot) /
            total_length(reference)`` (1.0 when None: the robot is the default).
    """

    def __init__(self, robot, reference=None) -> None:
        self.robot = robot
        #: lengths drawn by a generator are multiplied by this (dimensionless)
        self.scale = 1.0 if reference is None else total_length(robot) / total_length(reference)
        #: gaps and margins to the body are multiplied by this (never below the default's)
        self.gap_scale = max(self.scale, 1.0)
        self.n = int(robot.n_segments)
        self.pps = POINTS_PER_SEGMENT
        lim = np.asarray(robot.tendon_limits, dtype=float)
        self.lo, self.hi = lim[:, 0], lim[:, 1]
        self.body_radius = float(np.asarray(robot.radii, dtype=float).max())

    def backbone(self, q: np.ndarray) -> np.ndarray:
        """(M, 3) for q (3N,) or (T, M, 3) for q (T, 3N)."""
        return np.asarray(self.robot.backbone(np.asarray(q, dtype=float), points_per_segment=self.pps), dtype=float)

    def tip(self, q: np.ndarray) -> np.ndarray:
        """(3,) end-effector position [m]."""
        return np.asarray(self.robot.tips(np.asarray(q, dtype=float)), dtype=float)[-1]

    def point(self, q: np.ndarray, sigma: float) -> np.ndarray:
        """(3,) backbone position at body coordinate sigma [m]."""
        return np.asarray(self.robot.position(np.asarray(q, dtype=float), float(sigma)), dtype=float)

    def clearance(self, q: np.ndarray, spheres: np.ndarray) -> float:
        """Least body clearance [m] of configuration q against spheres (K, 4) rows (x, y, z, r),
        over the backbone samples (the core's world model, unrefined)."""
        return float(_core.clearance(self.robot, np.asarray(q, dtype=float), np.asarray(spheres, dtype=float).reshape(-1, 4), self.pps, refine=False))


def _unit(v: np.ndarray) -> np.ndarray:
    n = float(np.linalg.norm(v))
    return v / n if n > 1e-12 else v


def _random_unit(rng: np.random.Generator) -> np.ndarray:
    while True:
        v = rng.normal(size=3)
        n = float(np.linalg.norm(v))
        if n > 1e-6:
            return v / n


def _perpendicular(rng: np.random.Generator, axis: np.ndarray) -> np.ndarray:
    """A random unit vector perpendicular to ``axis``."""
    a = _unit(axis)
    while True:
        v = _random_unit(rng)
        w = v - a * float(a @ v)
        if np.linalg.norm(w) > 1e-3:
            return _unit(w)


def _tangent(body: _Body, q: np.ndarray, sigma: float) -> np.ndarray:
    """Unit backbone tangent at sigma (the core's analytic tangent)."""
    return np.asarray(body.robot.tangent(np.asarray(q, dtype=float), float(sigma)), dtype=float)



def _vec(v: np.ndarray) -> list[float]:
    return [round(float(x), 6) for x in v]


def _static(center: np.ndarray, r: float) -> dict[str, Any]:
    return {"center": _vec(center), "radius": round(float(r), 6)}


