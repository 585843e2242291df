"""The ``faults`` benchmark family: the chapter's moving-obstacle cases (``moving`` and
``head-on``, alternating) with one sensor or actuator fault injected each (issue 14's list).

Case ``i`` of ``generate_faults(n, seed, fault=...)`` is base case ``i // 2`` of ``moving`` (even
``i``) or ``head-on`` (odd ``i``) with the fault applied, so the fault-free baseline on the same
cases is ``generate_faults(n, seed, fault="none")``. Without ``fault``, case ``i`` takes the
fault :data:`FAULTS`\\ ``[i % len(FAULTS)]`` (one family mixing them all, for ``continuum-nav
bench --family faults``). Faults that start late start at :data:`FAULT_START` [s], after the
estimator is normally ready.

Faults (:data:`FAULTS`; keys of the scenario's ``[sensor]`` and ``[faults]`` tables):

``outliers-10``, ``outliers-30``
    10 % / 30 % of tip readings are outliers (``sensor.outlier_rate``, 20 mm scale).
``outlier-bursts``
    bursts of 20 ticks of outliers on every tip sensor, 0.5 bursts per second.
``dropout-100``
    every tip reading missing: the estimator never becomes ready.
``latency-5``
    tip readings arrive 5 ticks (50 ms) late.
``actuator-lag``
    first-order actuators, time constant 0.1 s.
``rate-saturation``
    the actuators saturate at 0.01 m/s (half the rate limit).
``stuck-sensor``
    the end tip sensor freezes at :data:`FAULT_START`.
``biased-sensor``
    the end tip sensor reads 5 mm off along x from :data:`FAULT_START`.
``stuck-tendon``
    the tendon the goal needs most never moves (stuck from the start).
``missed-30``
    the obstacle sensor misses each sphere on 30 % of ticks.
``obstacle-noise-10mm``
    10 mm standard deviation on every detected sphere centre.
``obstacle-noise-10mm-smoothed``
    the same, with the tracker's alpha-beta position filter on (``tracker.position_smoothing =
    0.8``; the default, 0, passes the sensed centres through).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .. import simulation
from .._core import Scenario
from . import registry
from .registry import Family, register

#: The faults, in report order.
FAULTS: tuple[str, ...] = (
    "outliers-10",
    "outliers-30",
    "outlier-bursts",
    "dropout-100",
    "latency-5",
    "actuator-lag",
    "rate-saturation",
    "stuck-sensor",
    "biased-sensor",
    "stuck-tendon",
    "missed-30",
    "obstacle-noise-10mm",
)

#: Faults the health monitor must flag (sensor or actuator faults it can see).
FLAGGED_FAULTS: tuple[str, ...] = ("stuck-sensor", "biased-sensor", "stuck-tendon")

#: Per flagged fault: the flag that names it and the flag that would misname it (None: none),
#: for the fault table's "named" column (a run names its fault when it raised the first and not
#: the second).
NAMING: dict[str, tuple[str, str | None]] = {
    "stuck-sensor": ("stuck_sensor", None),
    "biased-sensor": ("biased_sensor", "actuator"),
    "stuck-tendon": ("actuator", "biased_sensor"),
}


def named(fault: str, flags: list[str]) -> bool:
    """Whether a run of ``fault`` that raised ``flags`` named its fault (see :data:`NAMING`)."""
    want, wrong = NAMING[fault]
    return want in flags and (wrong is None or wrong not in flags)

FAULT_START = 1.5  #: start of the late faults [s]

#: A stuck tendon showed when the loop commanded it at least this far [m] after its onset (twice
#: the tip sensors' 1 mm noise standard deviation), or when a flag was raised.
MANIFEST_MOTION = 2e-3
#: A biased sensor showed when the run went on at least this long [s] after the bias started
#: (the stuck test's `identify_window`, 50 ticks of 10 ms), or when a flag was raised.
MANIFEST_TIME = 0.5


def manifested(fault: str, flags: list[str], duration: float, commands: np.ndarray | None, dt: float, stuck: int | None) -> bool | None:
    """Whether a run of ``fault`` gave its fault the chance to show (the fault table's observable
    denominator beside the all-runs count; None: not a fault of :data:`NAMING` with such a test).

    Args:
        fault: the fault's name.
        flags: the health flags the run raised (a flag raised: the fault showed).
        duration: the run's duration [s].
        commands: the commanded rates (T, 3N) [m/s] (stuck-tendon only; else None).
        dt: the control period [s].
        stuck: the stuck tendon's index (stuck-tendon only).
    """
    if fault == "biased-sensor":
        return bool(flags) or duration >= FAULT_START + MANIFEST_TIME
    if fault == "stuck-tendon" and commands is not None and stuck is not None:
        return bool(flags) or float(dt * np.abs(commands[:, stuck]).sum()) >= MANIFEST_MOTION
    return None

_BASES = ("moving", "head-on")

#: Tracker settings of the faults that change them.
_TRACKER: dict[str, dict[str, Any]] = {"obstacle-noise-10mm-smoothed": {"position_smoothing": 0.8}}


def fault_tables(fault: str, q_goal: np.ndarray, n_segments: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """The ``[sensor]`` overrides and ``[faults]`` table of ``fault`` for a case whose goal tendon
    state is ``q_goal`` (3N,)."""
    end = n_segments - 1
    table: dict[str, tuple[dict[str, Any], dict[str, Any]]] = {
        "none": ({}, {}),
        "outliers-10": ({"outlier_rate": 0.1}, {}),
        "outliers-30": ({"outlier_rate": 0.3}, {}),
        "outlier-bursts": ({}, {"outlier_bursts": {"rate": 0.5, "length": 20, "scale": 0.02}}),
        "dropout-100": ({"dropout": 1.0}, {}),
        "latency-5": ({}, {"tip_latency": 5}),
        "actuator-lag": ({}, {"actuator_lag": 0.1}),
        "rate-saturation": ({}, {"rate_saturation": 0.01}),
        "stuck-sensor": ({}, {"stuck_sensor": {"tip": end, "start": FAULT_START}}),
        "biased-sensor": ({}, {"biased_sensor": {"tip": end, "vector": [0.005, 0.0, 0.0], "start": FAULT_START}}),
        "stuck-tendon": ({}, {"stuck_tendon": {"index": int(np.argmax(np.abs(q_goal))), "start": 0.0}}),
        "missed-30": ({}, {"missed_detection": 0.3}),
        "obstacle-noise-10mm": ({}, {"obstacle_noise": 0.01}),
        "obstacle-noise-10mm-smoothed": ({}, {"obstacle_noise": 0.01}),
    }
    if fault not in table:
        raise ValueError(f"fault: expected 'none' or one of {', '.join(FAULTS)}, got {fault!r}")
    return table[fault]


def _base_cases(family: str, n: int, seed: int, robot: dict[str, Any] | None = None) -> list[Any]:
    """The first ``n`` Case objects of a base family, from the registry (for the ``[robot]``
    table ``robot``, None: the family's default)."""
    cases = registry.family(family).cases
    if cases is None:
        raise ValueError(f"family {family!r} gives no Case objects to build faults on")
    return cases(n, seed) if robot is None else cases(n, seed, robot)


def generate_faults(n: int, seed: int = 0, fault: str | None = None, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    """``n`` scenario dicts of the ``faults`` family (see the module documentation), named
    ``faults-{fault}-{seed}-{i:04d}``; ``robot``: a ``[robot]`` table for the base cases instead
    of their default robot."""
    if int(n) < 0:
        raise ValueError(f"n: expected a non-negative number of cases, got {n}")
    if fault is not None:
        fault_tables(fault, np.zeros(9), 3)  # checks the name
    n = int(n)
    # the base families come from the registry (their Case objects carry the goal tendon state)
    per_base = {b: _base_cases(b, (n + 1 - k) // 2, seed, robot) for k, b in enumerate(_BASES)}
    out = []
    for i in range(n):
        case = per_base[_BASES[i % 2]][i // 2]
        kind = fault if fault is not None else FAULTS[i % len(FAULTS)]
        sensor, faults = fault_tables(kind, case.q_goal, len(case.q_goal) // 3)
        sc = dict(case.scenario)
        sc["name"] = f"faults-{kind}-{seed}-{i:04d}"
        sc["description"] = f"{sc['description']}; fault: {kind}"
        sc["sensor"] = {**sc["sensor"], **sensor}
        if faults:
            sc["faults"] = faults
        if kind in _TRACKER:
            sc["tracker"] = _TRACKER[kind]
        sc.pop("navigator", None)  # the default navigator
        out.append(sc)
    return out


#: The estimator's health flags (metrics ``health_<flag>``: ticks the flag was raised).
FLAGS: tuple[str, ...] = ("rejecting", "inconsistent", "stuck_sensor", "biased_sensor", "actuator", "lockout")
#: The method of :func:`fault_row` that runs the scenario's own navigator (the faults cases keep
#: the default one).
DEFAULT = "default"


def fault_of(name: str) -> str:
    """The fault of a case name ``faults-<fault>-<seed>-<index>``."""
    return name.split("-", 1)[1].rsplit("-", 2)[0]


def fault_row(case: dict[str, Any], method: str = DEFAULT) -> dict[str, Any]:
    """One run -> the fault table's row (benches/fault_table.py); never raises.

    Args:
        case: a case of :func:`generate_faults`.
        method: a navigation method, or :data:`DEFAULT` for the scenario's own navigator.

    Returns:
        fault, case, method, error (None or "ExceptionType: message"; then nothing else), and
        collided, reached, min_clearance [m], flags (the :data:`FLAGS` raised at least once),
        retreat_ticks and manifested (:func:`manifested`).
    """
    base = {"fault": fault_of(case["name"]), "case": case["name"], "method": method}
    stuck = case.get("faults", {}).get("stuck_tendon", {}).get("index")
    try:
        sc = Scenario.from_dict(case)
        res = simulation.simulate(sc, method=None if method == DEFAULT else method, seed=case["seed"], record=stuck is not None)
        m: dict[str, Any] = dict(res.metrics)
        commands = np.asarray(res.commands) if stuck is not None else None
    except Exception as e:  # noqa: BLE001 - a failing case is a result
        return {**base, "error": f"{type(e).__name__}: {e}"}
    flags = [f for f in FLAGS if m[f"health_{f}"] > 0]
    return {
        **base,
        "error": None,
        "collided": bool(m["collided"]),
        "reached": bool(m["reached"]),
        "min_clearance": float(m["min_clearance"]),
        "flags": flags,
        "retreat_ticks": int(m["retreat_ticks"]),
        "manifested": manifested(base["fault"], flags, float(m["duration"]), commands, float(sc.dt), stuck),
    }


#: The fault-injection family.
FAULT_FAMILIES: tuple[str, ...] = ("faults",)

def _generate(n: int, seed: int, _duration: float | None, robot: dict[str, Any] | None = None) -> list[dict[str, Any]]:
    return generate_faults(n, seed, robot=robot)


register(Family(name=FAULT_FAMILIES[0], group="faults", generate=_generate,
                fixed_duration="the faults family keeps its base cases' durations"))
