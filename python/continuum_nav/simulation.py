"""Running scenarios: one call into the Rust closed loop, no per-tick FFI."""

from __future__ import annotations

from . import scenarios
from ._core import Scenario
from ._core import simulate as _simulate
from .result import Result


def simulate(scenario: Scenario | str, method: str | None = None, seed: int | None = None, *, record: bool = True) -> Result:
    """Runs the closed loop of Fig. 11.6 over a whole scenario.

    Args:
        scenario: a :class:`Scenario`, or the name of a built-in one.
        method: "guarded", "electric", "magnetic" or "none"; default: the scenario's navigator method.
        seed: seed of the sensor noise; default: the scenario's ``seed``.
        record: keep every per-tick array; ``False`` keeps only the metrics and the clearance
            series (sweeps).

    Returns:
        The :class:`Result` built in Rust: arrays over ticks, the metrics of docs/design.md and
        the scenario that actually ran. A scenario with
        ``[plant] model = "cosserat"`` runs the same Rust loop on the Cosserat-rod plant of
        :mod:`continuum_nav.physics` (the optional ``physics`` extra; slow path: the rod steps
        in Python/numba between ticks, the only per-tick FFI crossing).
    """
    if isinstance(scenario, str):
        scenario = scenarios.get(scenario)
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario or a built-in name, got {type(scenario).__name__}")
    if seed is not None and (not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 2**64):
        raise ValueError(f"seed: expected an integer in [0, 2**64), got {seed!r}")
    if scenario.plant == "cosserat":
        return _simulate_cosserat(scenario, method, seed, bool(record))
    return _simulate(scenario, method, seed, bool(record))


def _simulate_cosserat(scenario: Scenario, method: str | None, seed: int | None, record: bool) -> Result:
    """The Cosserat plant (imported here: PyElastica is an optional extra; a missing one is an
    ImportError that says ``pip install 'continuum-nav[physics]'``)."""
    from .physics import simulate_cosserat

    return simulate_cosserat(scenario, method=method, seed=seed, record=record)
