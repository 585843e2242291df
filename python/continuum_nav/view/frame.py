"""What one drawn frame of the 3D view shows, and the recent history for the live plots.

Both the live loop (:mod:`.live`) and the replay (:mod:`.replay`) produce :class:`Frame` objects;
the scene (:mod:`.scene`) and the panels (:mod:`.panels`) only read them. N segments, K spheres.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Frame", "History"]


@dataclass
class Frame:
    """The state at one tick.

    Attributes:
        t: time [s]; tick: tick index.
        q_true, q_est: (3N,) true and estimated tendon deviations [m].
        readings: (N, 3) tip sensor readings [m] (NaN rows: missing).
        spheres: (K, 4) true obstacle spheres (x, y, z, r) [m].
        cloud: (P, 3) obstacle points the sensor reported [m] (empty without a point sensor).
        goal: (3,) active goal [m].
        u: (3N,) tendon rates applied in this tick [m/s].
        info: the navigator's ``command_info`` dict on the estimate (v_goal, v_obs [m/s],
            contact, filtered), or None while the estimator is not ready.
        ready: the estimator had converged; active_segments: segments in the estimate.
        clearance: true body clearance [m] (+inf without obstacles); tip_error: |tip - goal| [m].
    """

    t: float
    tick: int
    q_true: np.ndarray
    q_est: np.ndarray
    readings: np.ndarray
    spheres: np.ndarray
    cloud: np.ndarray
    goal: np.ndarray
    u: np.ndarray
    info: dict[str, Any] | None
    ready: bool
    active_segments: int
    clearance: float
    tip_error: float


@dataclass
class History:
    """Ring buffer of per-tick scalars for the plots: time [s], clearance [m], tip error [m] and
    tendon rates (3N,) [m/s], the last ``capacity`` ticks."""

    n_tendons: int
    capacity: int = 3000
    _t: np.ndarray = field(init=False)
    _clear: np.ndarray = field(init=False)
    _err: np.ndarray = field(init=False)
    _u: np.ndarray = field(init=False)
    _n: int = field(init=False, default=0)

    def __post_init__(self) -> None:
        self.clear()

    def clear(self) -> None:
        self._t = np.zeros(self.capacity)
        self._clear = np.zeros(self.capacity)
        self._err = np.zeros(self.capacity)
        self._u = np.zeros((self.capacity, self.n_tendons))
        self._n = 0

    def push(self, t: float, clearance: float, tip_error: float, u: np.ndarray) -> None:
        i = self._n % self.capacity
        self._t[i], self._clear[i], self._err[i] = t, clearance, tip_error
        self._u[i] = u
        self._n += 1

    def extend(self, t: np.ndarray, clearance: np.ndarray, tip_error: np.ndarray, u: np.ndarray) -> None:
        """Appends a chunk of ticks: t, clearance, tip_error (L,), u (L, 3N)."""
        t = np.asarray(t, dtype=np.float64)[-self.capacity:]
        k = t.shape[0]
        if k == 0:
            return
        idx = (self._n + np.arange(k)) % self.capacity
        self._t[idx] = t
        self._clear[idx] = np.asarray(clearance, dtype=np.float64)[-k:]
        self._err[idx] = np.asarray(tip_error, dtype=np.float64)[-k:]
        self._u[idx] = np.asarray(u, dtype=np.float64).reshape(-1, self.n_tendons)[-k:]
        self._n += k

    def __len__(self) -> int:
        return min(self._n, self.capacity)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(t, clearance, tip_error, u) in time order, shapes (L,), (L,), (L,), (L, 3N)."""
        n = len(self)
        if self._n <= self.capacity:
            idx = np.arange(n)
        else:
            idx = (np.arange(n) + self._n) % self.capacity
        return self._t[idx], self._clear[idx], self._err[idx], self._u[idx]
