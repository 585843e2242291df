"""Sensors of the Cosserat loop: tip trackers on the rod's real segment ends, the range-limited
obstacle sensor (velocities and memory come from the core's ``SphereTracker``).

Same models as the Rust sensors (crates/continuum-nav-sim/src/sensor.rs): Gaussian tip noise
(``sensor.noise``), missing readings (``dropout``), outliers (``outlier_rate``, ``outlier_scale``);
obstacles reported as spheres or as surface points once within ``obstacle_range`` of the body
surface. The random streams come from ``numpy.random.Generator(PCG64(seed))``, not ChaCha8 as in
Rust, so a seed gives the same noise statistics but not the same draws as the
constant-curvature plant.
"""

from __future__ import annotations

from typing import Any

import numpy as np


class TipSensor:
    """3-DOF tip position trackers (eq. 11.9 plus noise) from the ``[sensor]`` table."""

    def __init__(self, spec: dict[str, Any]) -> None:
        self.noise = float(spec.get("noise", 1e-3))
        self.dropout = float(spec.get("dropout", 0.0))
        self.outlier_rate = float(spec.get("outlier_rate", 0.0))
        self.outlier_scale = float(spec.get("outlier_scale", 0.02))

    def read(self, tips: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """(N, 3) readings of the true tips (N, 3) [m]; a missing reading is a NaN row."""
        n = tips.shape[0]
        # Same number of draws per tip whatever the fault settings (as in Rust).
        drop = rng.random(n)
        outl = rng.random(n)
        e = rng.standard_normal((n, 3))
        o = rng.standard_normal((n, 3))
        y = tips + e * self.noise + np.where(np.asarray(outl < self.outlier_rate)[:, None], o * self.outlier_scale, 0.0)
        y[drop < self.dropout] = np.nan
        return y


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) points evenly spread on the unit sphere (the Rust sensor's lattice)."""
    golden = np.pi * (3.0 - np.sqrt(5.0))
    k = np.arange(n)
    z = 1.0 - 2.0 * (k + 0.5) / n
    r = np.sqrt(1.0 - z * z)
    a = golden * k
    return np.stack([r * np.cos(a), r * np.sin(a), z], axis=1)


class ObstacleSensor:
    """What the navigator may know of the spheres: those within range of the body surface."""

    def __init__(self, spec: dict[str, Any]) -> None:
        self.range = float(spec.get("obstacle_range", 0.08))
        self.model = spec.get("obstacle_model", "spheres") or "spheres"
        self.noise = float(spec.get("obstacle_noise", 0.0))
        self.unit = fibonacci_sphere(int(spec.get("points_per_obstacle", 64)))

    def sense(self, body: np.ndarray, body_radii: np.ndarray, spheres: np.ndarray, rng: np.random.Generator):
        """Seen obstacles from the true body points ``body`` (M, 3) with radii (M,).

        Returns:
            (spheres (K', 4), points (P, 3)) as the sensor reports them.
        """
        seen_s: list[np.ndarray] = []
        seen_p: list[np.ndarray] = []

        def clearance(x: np.ndarray) -> np.ndarray:  # (P, 3) -> (P,)
            return (np.linalg.norm(x[:, None, :] - body[None, :, :], axis=2) - body_radii[None, :]).min(axis=1)

        def jitter(m: int) -> np.ndarray:
            return rng.standard_normal((m, 3)) * self.noise if self.noise > 0 else np.zeros((m, 3))

        for s in spheres:
            c, r = s[:3], s[3]
            if clearance(c[None, :])[0] - r > self.range:
                continue
            if self.model == "points":
                x = c + self.unit * r
                x = x[clearance(x) <= self.range]
                if len(x):
                    seen_p.append(x + jitter(len(x)))
            else:
                seen_s.append(np.concatenate([c + jitter(1)[0], [r]]))
        return (np.array(seen_s).reshape(-1, 4), np.concatenate(seen_p) if seen_p else np.zeros((0, 3)))
