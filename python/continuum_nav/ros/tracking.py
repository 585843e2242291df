"""Velocity estimates of sphere obstacles by marker identity (``(ns, id)``), for the safety
filter's moving-obstacle margin. The same estimator as the Rust ``SphereTracker`` of
``cn.simulate`` (centre differences, exponential smoothing 0.7, a jump of more than a radius in
one update = another object), but matched by identity instead of by nearest centre."""

from __future__ import annotations

import numpy as np

__all__ = ["SphereTracker"]

SMOOTHING = 0.7


class SphereTracker:
    """Keeps the last centre, time and velocity of every sphere key."""

    def __init__(self) -> None:
        self._prev: dict[tuple[str, int], tuple[np.ndarray, float, float, np.ndarray]] = {}

    def update(self, keys: list[tuple[str, int]], spheres: np.ndarray, t: float) -> np.ndarray:
        """Spheres (K, 4) [m] seen at time t [s] -> their velocities (K, 3) [m/s] (zero for a
        sphere seen for the first time). Keys not in this update are forgotten."""
        vel = np.zeros((len(keys), 3))
        now: dict[tuple[str, int], tuple[np.ndarray, float, float, np.ndarray]] = {}
        for k, key in enumerate(keys):
            c, r = spheres[k, :3].copy(), float(spheres[k, 3])
            p = self._prev.get(key)
            if p is not None:
                pc, pr, pt, pv = p
                dt = t - pt
                if dt <= 0.0:  # the same snapshot again (or clocks out of order): keep the estimate
                    vel[k] = pv
                elif np.linalg.norm(c - pc) < r and abs(pr - r) <= 1e-3 * max(r, 1e-6):
                    vel[k] = pv * SMOOTHING + (c - pc) / dt * (1.0 - SMOOTHING)
            now[key] = (c, r, t, vel[k].copy())
        self._prev = now
        return vel
