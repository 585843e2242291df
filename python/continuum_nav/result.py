"""The outcome of one simulated run, built in Rust: arrays over ticks, the metrics of
docs/design.md, and the scenario that actually ran.

A :class:`Result` of T ticks, N segments and K spheres has:

- ``t`` (T,) time [s]; ``q_true``, ``q_est`` (T, 3N) true and estimated tendon deviations [m];
  ``commands`` (T, 3N) tendon rates [m/s]; ``measurements`` (T, N, 3) tip readings [m] (NaN row =
  missing); ``tips_true``, ``tips_est`` (T, N, 3) [m]; ``goals`` (T, 3) [m]; ``spheres`` (T, K, 4)
  ground-truth obstacles (x, y, z, r) [m]; ``clearance`` (T,) [m] (+inf without obstacles);
  ``tip_error`` (T,) [m]; ``ready`` (T,) bool; ``active_segments`` (T,);
- ``metrics`` (dict), ``scenario``, ``method``, ``seed``, ``robot``, ``n_ticks``, ``recorded``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._core import ARRAY_FIELDS, Robot, Scenario, SimResult

#: A simulated run (the Rust ``SimResult``).
Result = SimResult

__all__ = ["ARRAY_FIELDS", "AnyResult", "RecordedResult", "Result"]


@dataclass(frozen=True, eq=False)
class RecordedResult:
    """A run recorded outside the Rust loop (the ROS 2 sim node, the Cosserat plant), with the
    same fields as :class:`Result`, so that every output (figures, Parquet, MCAP) takes it."""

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
    method: str = "guarded"
    seed: int = 0
    recorded: bool = True

    @property
    def robot(self) -> Robot:
        """The robot of the scenario."""
        if self.scenario is None:
            raise ValueError("result has no scenario attached")
        return self.scenario.robot()

    @property
    def n_ticks(self) -> int:
        """Number of ticks recorded (T)."""
        return int(self.t.shape[0])


#: What every output (figures, Parquet, MCAP, GIF) takes: a run from ``simulate`` or one recorded
#: outside it.
AnyResult = Result | RecordedResult
