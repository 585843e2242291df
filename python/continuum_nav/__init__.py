"""continuum-nav: reactive navigation of multi-segment tendon-driven continuum robots.

Constant-curvature kinematics, the multistage extended Kalman filter that estimates the tendon
state from tip position sensors, and electromagnetism-inspired obstacle avoidance (electric- and
magnetic-field methods), after "Reactive Navigation for Continuum Manipulator in Unknown
Environments". The numerics live in the Rust extension :mod:`continuum_nav._core`; this package
is its Python face. Units are SI (m, rad, s).

>>> import continuum_nav as cn
>>> robot = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
>>> robot.tips([0.0] * 9)[-1].tolist()
[0.0, 0.0, 0.30000000000000004]
"""

from __future__ import annotations

from . import fields, scenarios
from ._core import (
    Controller,
    MultistageEKF,
    Navigator,
    PointCloud,
    Robot,
    Scenario,
    Session,
    SphereTracker,
    Supervisor,
    Spheres,
    VoxelMap,
    __version__,
)
from .result import Result
from .simulation import simulate

__all__ = [
    "Controller",
    "MultistageEKF",
    "Navigator",
    "PointCloud",
    "Result",
    "Robot",
    "Scenario",
    "Session",
    "SphereTracker",
    "Supervisor",
    "Spheres",
    "VoxelMap",
    "__version__",
    "fields",
    "scenarios",
    "simulate",
]
