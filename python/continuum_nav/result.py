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

from ._core import ARRAY_FIELDS, SimResult

#: A simulated run (the Rust ``SimResult``).
Result = SimResult

__all__ = ["ARRAY_FIELDS", "Result"]
