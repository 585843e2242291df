"""The plain-dict records the core returns, as ``TypedDict`` types for annotations and the API docs.

The core (``continuum_nav._core``, built in Rust) returns these as ordinary dicts; the types here
name their keys and value types (units SI: m, s; arrays are numpy float64). Definitions of the
metrics: docs/design.md "Metrics"; of safe mode and the health monitor: docs/safety.md.
"""

from __future__ import annotations

from typing import Literal, TypedDict

import numpy as np
from numpy.typing import NDArray

__all__ = ["CommandInfo", "Contact", "Health", "HealthFlags", "Metrics", "Mode"]

#: What a control tick did: navigate (goal attraction plus repulsion), or, in safe mode, hold
#: (zero rates) or retreat (back away from the nearest obstacle, tip task off).
Mode = Literal["navigate", "hold", "retreat"]


class Contact(TypedDict):
    """The contributing body-point/obstacle pair of a tick."""

    #: body coordinate of the body point, in [0, N]
    sigma: float
    #: (3,) the body point on the backbone [m]
    body: NDArray[np.float64]
    #: (3,) the nearest obstacle surface point [m]
    surface: NDArray[np.float64]
    #: distance from the body surface to the obstacle surface [m] (below 0: penetration)
    clearance: float


class CommandInfo(TypedDict):
    """The info dict of ``Navigator.command_info``, ``Navigator.safe_command_info`` and
    ``Supervisor.command``."""

    #: what the tick did
    mode: Mode
    #: (3,) attractive tip velocity [m/s]
    v_goal: NDArray[np.float64]
    #: (3,) repulsive velocity at the contributing body point [m/s]
    v_obs: NDArray[np.float64]
    #: the contributing pair, None without an obstacle in range
    contact: Contact | None
    #: the safety filter changed the command
    filtered: bool
    #: the barrier rows could not all hold: the command is the least-violating one
    infeasible: bool
    #: number of barrier rows the safety filter wrote this tick
    barriers: int
    #: the command tracks an escape plan in tendon space (after a stall far from the goal)
    escaping: bool


class HealthFlags(TypedDict):
    """One bool (or count) per health flag (``continuum_nav._core.HEALTH_FLAGS``)."""

    rejecting: bool | int
    inconsistent: bool | int
    stuck_sensor: bool | int
    biased_sensor: bool | int
    actuator: bool | int
    lockout: bool | int


class Health(TypedDict):
    """``MultistageEKF.health``: the estimator's health monitor (docs/safety.md)."""

    #: no flag raised on the last step
    healthy: bool
    #: flag -> raised on the last step
    flags: HealthFlags
    #: flag -> number of steps it was raised
    counts: HealthFlags
    #: covariance re-initialisations after lockouts
    reinits: int
    #: mean normalised innovation squared of the accepted readings over the window (NaN without any)
    mean_nis: float
    #: the monitor's settings (window [steps], limits; the scenario's ``[estimator.health]`` keys)
    config: dict[str, float]


class Metrics(TypedDict):
    """``SimResult.metrics`` / ``Result.metrics``: one definition everywhere (docs/design.md
    "Metrics"). Times in s, lengths in m, ``*_us_per_tick`` in microseconds per tick."""

    method: str
    seed: int
    ticks: int
    #: simulated time [s]
    duration: float
    #: min clearance < 0
    collided: bool
    #: least body clearance over the run [m] (+inf without obstacles)
    min_clearance: float
    #: every position goal reached
    reached: bool
    goals_reached: int
    position_goals: int
    #: when the last position goal was first reached [s]; None when not reached
    time_to_goal: float | None
    final_tip_error: float
    path_length: float
    #: when the estimate became ready [s]; None when it never did
    ready_time: float | None
    #: when each segment joined the estimate [s]
    stage_times: list[float | None]
    #: RMSE of the estimated tip positions after ready [m]; None before
    tip_rmse: float | None
    #: RMSE of the estimated backbone after ready [m]; None before
    backbone_rmse: float | None
    max_length_change: float
    mean_length_change: float
    us_per_tick: float
    estimator_us_per_tick: float
    navigator_us_per_tick: float
    rejected_readings: int
    filtered_ticks: int
    hold_ticks: int
    retreat_ticks: int
    health_rejecting: int
    health_inconsistent: int
    health_stuck_sensor: int
    health_biased_sensor: int
    health_actuator: int
    health_lockout: int
    reinits: int
