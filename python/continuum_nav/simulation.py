"""Running scenarios: one call into the Rust closed loop, no per-tick FFI."""

from __future__ import annotations

import json

import numpy as np

from . import _core
from ._core import Scenario
from .result import ARRAY_FIELDS, Result


def simulate(scenario: Scenario | str, method: str | None = None, seed: int | None = None) -> Result:
    """Runs the closed loop of Fig. 11.6 over a whole scenario.

    Args:
        scenario: a :class:`Scenario`, or the name of a built-in one.
        method: "electric", "magnetic" or "none"; default: the scenario's navigator method.
        seed: seed of the sensor noise; default: the scenario's ``seed``.

    Returns:
        The :class:`Result` (arrays over ticks and the metrics of DESIGN.md). A scenario with
        ``[plant] model = "cosserat"`` runs on the Cosserat-rod plant of
        :mod:`continuum_nav.physics` (the optional ``physics`` extra; slow path, the rod steps
        in Python/numba between the Rust estimator and navigator calls).
    """
    from . import scenarios

    if isinstance(scenario, str):
        scenario = scenarios.get(scenario)
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario or a built-in name, got {type(scenario).__name__}")
    if seed is not None and (not isinstance(seed, (int, np.integer)) or isinstance(seed, bool) or seed < 0):
        raise ValueError(f"seed: expected a non-negative integer, got {seed!r}")
    if scenario.to_dict().get("plant", {}).get("model") == "cosserat":
        return _simulate_cosserat(scenario, method, None if seed is None else int(seed))
    arrays, metrics_json = _core.simulate(scenario, method, None if seed is None else int(seed))
    metrics = json.loads(metrics_json)
    if metrics.get("min_clearance") is None:
        metrics["min_clearance"] = float("inf")
    used = scenario.to_dict()
    used["navigator"]["method"] = metrics["method"]
    used["seed"] = metrics["seed"]
    return Result(
        **{k: arrays[k] for k in ARRAY_FIELDS},
        metrics=metrics,
        scenario=Scenario.from_dict(used),
        method=metrics["method"],
        seed=int(metrics["seed"]),
    )


def _simulate_cosserat(scenario: Scenario, method: str | None, seed: int | None) -> Result:
    """The Cosserat plant (lazy import: PyElastica is an optional extra; a missing one is an
    ImportError that says ``pip install 'continuum-nav[physics]'``)."""
    from .physics import simulate_cosserat

    return simulate_cosserat(scenario, method=method, seed=seed)
