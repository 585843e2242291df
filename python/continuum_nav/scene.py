"""What every view of a run shares (figures, GIF, MCAP, the browser view): segment colours, the
backbone sampling and its per-segment slices, sphere meshes, scene bounds and the goal tolerance.
No plotting library is imported here."""

from __future__ import annotations

import colorsys
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

if TYPE_CHECKING:  # pragma: no cover
    from .result import AnyResult

__all__ = [
    "POINTS_PER_SEGMENT",
    "backbones",
    "goal_tolerance",
    "hex_rgb",
    "scene_limits",
    "segment_colors",
    "segment_slices",
    "sphere_extent_points",
    "sphere_mesh",
]

#: Backbone sample points per segment used for drawing.
POINTS_PER_SEGMENT = 16


def segment_colors(n: int) -> list[Any]:
    """Colours of the segments, base first: red, green, blue for 3 segments, a colormap otherwise."""
    if n == 3:
        return ["#d62728", "#2ca02c", "#1f77b4"]
    # Evenly spaced hues from red toward violet (no plotting library needed: MCAP uses these too).
    hues = np.linspace(0.0, 0.75, n) if n > 1 else [0.0]
    return ["#{:02x}{:02x}{:02x}".format(*(round(255 * c) for c in colorsys.hsv_to_rgb(float(h), 0.8, 0.85))) for h in hues]

def sphere_mesh(center: Sequence[float], radius: float, nu: int = 18, nv: int = 10):
    """(X, Y, Z) grids, each (nv, nu), of a sphere surface [m] for plot_wireframe/plot_surface."""
    u = np.linspace(0.0, 2.0 * np.pi, nu)
    v = np.linspace(0.0, np.pi, nv)
    x = center[0] + radius * np.outer(np.sin(v), np.cos(u))
    y = center[1] + radius * np.outer(np.sin(v), np.sin(u))
    z = center[2] + radius * np.outer(np.cos(v), np.ones_like(u))
    return x, y, z

def backbones(result: AnyResult, idx: np.ndarray, pps: int = POINTS_PER_SEGMENT) -> tuple[np.ndarray, np.ndarray]:
    """True and estimated backbone points at ticks ``idx``: two (len(idx), N*pps+1, 3) arrays [m].

    One call of ``robot.backbone`` per state array (no per-tick FFI).
    """
    robot = result.robot
    idx = np.asarray(idx, dtype=int)
    q_true = np.asarray(result.q_true, dtype=np.float64)[idx]
    q_est = np.asarray(result.q_est, dtype=np.float64)[idx]
    bt = np.asarray(robot.backbone(q_true, points_per_segment=pps), dtype=np.float64)
    be = np.asarray(robot.backbone(q_est, points_per_segment=pps), dtype=np.float64)
    return bt.reshape(len(idx), -1, 3), be.reshape(len(idx), -1, 3)

def segment_slices(n_segments: int, pps: int = POINTS_PER_SEGMENT) -> list[slice]:
    """Row slices of a backbone array, one per segment (adjacent segments share their joint)."""
    return [slice(i * pps, (i + 1) * pps + 1) for i in range(n_segments)]

def scene_limits(points: np.ndarray, margin: float = 0.1) -> tuple[np.ndarray, float]:
    """Centre (3,) and half-width [m] of a cube containing all finite ``points`` (..., 3)."""
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    p = p[np.all(np.isfinite(p), axis=1)]
    if p.size == 0:
        return np.zeros(3), 0.1
    lo, hi = p.min(axis=0), p.max(axis=0)
    half = 0.5 * float(np.max(hi - lo)) * (1.0 + margin)
    return 0.5 * (lo + hi), max(half, 1e-3)

def sphere_extent_points(spheres: np.ndarray) -> np.ndarray:
    """Axis-aligned corner points (M*2, 3) [m] of spheres (..., 4) for bounding boxes."""
    s = np.asarray(spheres, dtype=np.float64).reshape(-1, 4)
    if s.size == 0:
        return np.zeros((0, 3))
    c, r = s[:, :3], s[:, 3:4]
    return np.concatenate([c - r, c + r])

def goal_tolerance(result: AnyResult) -> float:
    """The scenario's goal tolerance [m] (5 mm when unknown)."""
    sc = getattr(result, "scenario", None)
    return float(getattr(sc, "goal_tolerance", 5e-3) if sc is not None else 5e-3)


def hex_rgb(color: str) -> tuple[float, float, float]:
    """``"#rrggbb"`` as (r, g, b) in [0, 1]."""
    c = color.lstrip("#")
    if len(c) != 6:
        raise ValueError(f"color: expected '#rrggbb', got {color!r}")
    return tuple(int(c[k : k + 2], 16) / 255.0 for k in (0, 2, 4))  # type: ignore[return-value]
