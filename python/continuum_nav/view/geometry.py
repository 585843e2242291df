"""Mesh and marker geometry of the 3D view (pure numpy, no viewer dependency).

Everything here is vectorised over the backbone samples: one call builds a whole tube from the
poses the Rust core returns (``Robot.pose(q, sigmas)``, shape (M, 4, 4)). Lengths in metres.
"""

from __future__ import annotations

import numpy as np

__all__ = ["TubeMesh", "segment_of", "fibonacci_sphere", "arrow_segments"]


def segment_of(sigmas: np.ndarray, n_segments: int) -> np.ndarray:
    """Segment index (0-based) of each body coordinate sigma (M,): sigma in (i, i+1] is segment i;
    sigma = 0 (the base) is segment 0."""
    s = np.asarray(sigmas, dtype=np.float64)
    return np.clip(np.ceil(s).astype(np.int64) - 1, 0, n_segments - 1)


class TubeMesh:
    """A closed tube of varying radius around a sampled backbone.

    The topology (faces) is fixed by the number of backbone samples M and of ring vertices R;
    :meth:`vertices` maps poses to the (M*R + 2, 3) vertex array (two cap centres at the end).
    """

    def __init__(self, radii: np.ndarray, ring: int = 16):
        """radii: (M,) tube radius at each backbone sample [m]; ring: vertices per cross-section."""
        self.radii = np.asarray(radii, dtype=np.float64).reshape(-1)
        self.ring = int(ring)
        m, r = self.radii.size, self.ring
        if m < 2 or r < 3:
            raise ValueError(f"tube: expected >= 2 samples and >= 3 ring vertices, got {m} and {r}")
        ang = 2.0 * np.pi * np.arange(r) / r
        self._cos, self._sin = np.cos(ang), np.sin(ang)
        i = np.arange(m - 1)[:, None] * r
        k = np.arange(r)[None, :]
        a, b = i + k, i + (k + 1) % r
        c, d = a + r, b + r
        side = np.concatenate([np.stack([a, b, c], -1), np.stack([b, d, c], -1)], axis=1).reshape(-1, 3)
        base_c, tip_c = m * r, m * r + 1
        kk = np.arange(r)
        base = np.stack([np.full(r, base_c), (kk + 1) % r, kk], -1)
        last = (m - 1) * r
        tip = np.stack([np.full(r, tip_c), last + kk, last + (kk + 1) % r], -1)
        self.faces = np.concatenate([side, base, tip]).astype(np.uint32)

    def vertices(self, poses: np.ndarray) -> np.ndarray:
        """poses: (M, 4, 4) homogeneous backbone frames (z = tangent). Returns (M*R + 2, 3) float32."""
        p = poses[:, :3, 3]
        e1, e2 = poses[:, :3, 0], poses[:, :3, 1]
        ring = self._cos[None, :, None] * e1[:, None, :] + self._sin[None, :, None] * e2[:, None, :]
        v = p[:, None, :] + self.radii[:, None, None] * ring
        return np.concatenate([v.reshape(-1, 3), p[[0, -1]]]).astype(np.float32)


def fibonacci_sphere(n: int) -> np.ndarray:
    """(n, 3) points evenly spread on the unit sphere (the lattice the core's point sensor uses)."""
    k = np.arange(int(n), dtype=np.float64)
    z = 1.0 - 2.0 * (k + 0.5) / max(int(n), 1)
    r = np.sqrt(np.clip(1.0 - z * z, 0.0, None))
    a = np.pi * (3.0 - np.sqrt(5.0)) * k
    return np.stack([r * np.cos(a), r * np.sin(a), z], -1)


def arrow_segments(starts: np.ndarray, vectors: np.ndarray, seconds: float) -> np.ndarray:
    """(K, 2, 3) start/end points of arrows for velocities ``vectors`` (K, 3) [m/s] drawn at
    ``starts`` (K, 3) [m], each as long as the distance covered in ``seconds`` [s]."""
    s = np.asarray(starts, dtype=np.float64).reshape(-1, 3)
    v = np.asarray(vectors, dtype=np.float64).reshape(-1, 3)
    return np.stack([s, s + v * float(seconds)], axis=1)
