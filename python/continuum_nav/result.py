"""The outcome of one simulated run: arrays over ticks plus the metrics of DESIGN.md."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._core import Robot, Scenario

#: Names of the per-tick arrays of a :class:`Result`, in the order the core returns them.
ARRAY_FIELDS = (
    "t",
    "q_true",
    "q_est",
    "commands",
    "measurements",
    "tips_true",
    "tips_est",
    "goals",
    "spheres",
    "clearance",
    "tip_error",
    "ready",
    "active_segments",
)


@dataclass(frozen=True, eq=False)
class Result:
    """A simulated run. T ticks, N segments, K spheres (those that exist in the scenario).

    Attributes:
        t: (T,) time [s].
        q_true: (T, 3N) true tendon deviations [m] at the start of each tick.
        q_est: (T, 3N) estimated tendon deviations [m] after the tick's EKF step.
        commands: (T, 3N) tendon rates u_k [m/s] applied during the tick.
        measurements: (T, N, 3) tip sensor readings [m]; a NaN row is a missing reading.
        tips_true: (T, N, 3) true tip positions [m].
        tips_est: (T, N, 3) estimated tip positions [m].
        goals: (T, 3) active goal [m].
        spheres: (T, K, 4) obstacle spheres (x, y, z, r) [m], ground truth.
        clearance: (T,) min over the whole body of distance to any obstacle surface minus body
            radius [m], on the true state (+inf without obstacles).
        tip_error: (T,) |p_tip(q_true) - goal| [m].
        ready: (T,) whether the estimator had converged (navigation active).
        active_segments: (T,) number of segments in the estimate.
        metrics: the scalar metrics (see DESIGN.md / README "Output reference").
        scenario: the scenario that was run (with the method and seed actually used).
        method: "electric", "magnetic" or "none".
        seed: the noise seed.
    """

    t: np.ndarray
    q_true: np.ndarray
    q_est: np.ndarray
    commands: np.ndarray
    measurements: np.ndarray
    tips_true: np.ndarray
    tips_est: np.ndarray
    goals: np.ndarray
    spheres: np.ndarray
    clearance: np.ndarray
    tip_error: np.ndarray
    ready: np.ndarray
    active_segments: np.ndarray
    metrics: dict[str, Any] = field(default_factory=dict)
    scenario: Scenario | None = None
    method: str = "magnetic"
    seed: int = 0

    @property
    def robot(self) -> Robot:
        """The robot of the scenario."""
        if self.scenario is None:
            raise ValueError("result has no scenario attached")
        return self.scenario.robot()

    @property
    def n_ticks(self) -> int:
        return int(self.t.shape[0])

    def __repr__(self) -> str:
        m = self.metrics
        return (
            f"Result(method={self.method!r}, ticks={self.n_ticks}, collided={m.get('collided')}, "
            f"reached={m.get('reached')}, min_clearance={m.get('min_clearance')})"
        )
