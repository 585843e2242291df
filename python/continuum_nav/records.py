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

Mode = Literal["navigate", "hold", "retreat"]
"""What a control tick did: navigate (goal attraction plus repulsion), or, in safe mode, hold
(zero rates) or retreat (back away from the nearest obstacle, tip task off)."""


class Contact(TypedDict):
    """The contributing body-point/obstacle pair of a tick.

    Attributes:
        sigma (float): body coordinate of the body point, in [0, N]
        body (NDArray[np.float64]): (3,) the body point on the backbone [m]
        surface (NDArray[np.float64]): (3,) the nearest obstacle surface point [m]
        clearance (float): distance from the body surface to the obstacle surface [m] (below 0: penetration)
    """

    sigma: float
    body: NDArray[np.float64]
    surface: NDArray[np.float64]
    clearance: float


class CommandInfo(TypedDict):
    """The info dict of ``Navigator.command_info``, ``Navigator.safe_command_info`` and
    ``Supervisor.command``.

    Attributes:
        mode (Mode): what the tick did
        v_goal (NDArray[np.float64]): (3,) attractive tip velocity [m/s]
        v_obs (NDArray[np.float64]): (3,) repulsive velocity at the contributing body point [m/s]
        contact (Contact | None): the contributing pair, None without an obstacle in range
        filtered (bool): the safety filter changed the command
        infeasible (bool): the barrier rows could not all hold: the command is the least-violating one
        barriers (int): number of barrier rows the safety filter wrote this tick
        escaping (bool): the command tracks an escape plan in tendon space (after a stall far from the goal)
        margin (float): the margin the barrier rows kept this tick [m]
    """

    mode: Mode
    v_goal: NDArray[np.float64]
    v_obs: NDArray[np.float64]
    contact: Contact | None
    filtered: bool
    infeasible: bool
    barriers: int
    escaping: bool
    margin: float


class HealthFlags(TypedDict):
    """One bool (or count) per health flag (``continuum_nav._core.HEALTH_FLAGS``; the thresholds and
    their defaults: docs/safety.md).

    Attributes:
        rejecting (bool | int): a sensor's rejected fraction over the window exceeds ``rejected_rate``
        inconsistent (bool | int): the mean NIS of the accepted readings exceeds ``nis_limit``
        stuck_sensor (bool | int): a sensor repeats the same reading while the tendons are commanded to move
        biased_sensor (bool | int): one sensor's whitened innovations sum exceeds ``bias_limit``
        actuator (bool | int): a commanded tendon motion is missing from the estimate
        lockout (bool | int): one sensor's readings rejected ``lockout_ticks`` times in a row
    """

    rejecting: bool | int
    inconsistent: bool | int
    stuck_sensor: bool | int
    biased_sensor: bool | int
    actuator: bool | int
    lockout: bool | int


class Health(TypedDict):
    """``MultistageEKF.health``: the estimator's health monitor (docs/safety.md).

    Attributes:
        healthy (bool): no flag raised on the last step
        flags (HealthFlags): flag -> raised on the last step
        counts (HealthFlags): flag -> number of steps it was raised
        reinits (int): covariance re-initialisations after lockouts
        mean_nis (float): mean normalised innovation squared of the accepted readings over the window (NaN without any)
        noise_scale (float): the factor on the process noise for the next step (1 unless the innovations showed model error)
        adapted_ticks (int): steps on which that factor was above 1
        config (dict[str, float]): the monitor's settings (window [steps], limits; the scenario's ``[estimator.health]`` keys)
        stuck_tendons (list[bool]): per tendon (3N): found stuck, held fixed (docs/faults.md "Isolation")
        excluded_sensors (list[bool]): per tip sensor (N): excluded from the update as biased
        unhandled (bool): a flag is raised that isolation has not dealt with (the navigator is in safe mode)
        actuator_model (dict[str, float] | None): the actuator model the prediction uses: ``tau`` [s] (first-order lag, 0: none)
            and ``cap`` [m/s] (rate cap, inf: none); None: the commanded rates (docs/faults.md)
    """

    healthy: bool
    flags: HealthFlags
    counts: HealthFlags
    reinits: int
    mean_nis: float
    noise_scale: float
    adapted_ticks: int
    config: dict[str, float]
    stuck_tendons: list[bool]
    excluded_sensors: list[bool]
    unhandled: bool
    actuator_model: dict[str, float] | None


class Metrics(TypedDict):
    """``SimResult.metrics`` / ``Result.metrics``: one definition everywhere (docs/design.md
    "Metrics"). Times in s, lengths in m, ``*_us_per_tick`` in microseconds per tick.

    Attributes:
        method (str): the navigation method of the run
        seed (int): seed of the sensor noise
        ticks (int): ticks simulated
        duration (float): simulated time [s]
        collided (bool): min clearance < 0
        held (bool): reached, and still within the goal tolerance at the end
        success (bool): reached, held and not collided (the one success of every table)
        min_clearance (float): least body clearance over the run [m] (+inf without obstacles)
        reached (bool): every position goal reached
        goals_reached (int): position goals reached
        position_goals (int): position goals of the scenario
        time_to_goal (float | None): when the last position goal was first reached [s]; None when not reached
        final_tip_error (float): tip distance to the goal at the end [m]
        path_length (float): length of the tip's path [m]
        ready_time (float | None): when the estimate became ready [s]; None when it never did
        stage_times (list[float | None]): when each segment joined the estimate [s]
        tip_rmse (float | None): RMSE of the estimated tip positions after ready [m]; None before
        backbone_rmse (float | None): RMSE of the estimated backbone after ready [m]; None before
        max_length_change (float): largest |s_i - L_i| over the run [m]
        mean_length_change (float): mean |s_i - L_i| [m]
        us_per_tick (float): estimator + navigator time per tick [us] (machine dependent)
        estimator_us_per_tick (float): estimator time per tick [us]
        navigator_us_per_tick (float): navigator time per tick [us]
        rejected_readings (int): tip readings rejected by the outlier gate
        filtered_ticks (int): ticks in which the safety filter changed the command
        infeasible_ticks (int): ticks in which the safety filter's rows could not all hold (an
            assumption of the guarantee failed: docs/safety.md)
        margin_max (float): largest margin the rows kept [m] (barrier_margin, or the estimate's
            3-sigma backbone error when larger)
        hold_ticks (int): safe-mode ticks that held (zero rates)
        retreat_ticks (int): safe-mode ticks that retreated
        health_rejecting (int): ticks the health flag was raised (one key per flag of HEALTH_FLAGS)
        health_inconsistent (int): as health_rejecting
        health_stuck_sensor (int): as health_rejecting
        health_biased_sensor (int): as health_rejecting
        health_actuator (int): as health_rejecting
        health_lockout (int): as health_rejecting
        reinits (int): covariance re-initialisations after lockouts
        plant (str): the plant that was driven ("constant-curvature", "cosserat", ...)
        shape_error_rms (float | None): physical plants: RMS distance of the real segment ends
            from the constant-curvature tips of the measured q [m]; None on constant curvature
        shape_error_max (float | None): as shape_error_rms, largest [m]
        body_error_p99 (float | None): physical plants: 99th percentile over ready ticks of the
            largest estimated-vs-real backbone distance [m]; None on constant curvature
        body_error_max (float | None): as body_error_p99, largest [m]

    A plant's own figures (``Plant.metrics()``, e.g. the rod's ``plant_us_per_tick``) are added
    by name.
    """

    method: str
    seed: int
    ticks: int
    duration: float
    collided: bool
    held: bool
    success: bool
    min_clearance: float
    reached: bool
    goals_reached: int
    position_goals: int
    time_to_goal: float | None
    final_tip_error: float
    path_length: float
    ready_time: float | None
    stage_times: list[float | None]
    tip_rmse: float | None
    backbone_rmse: float | None
    max_length_change: float
    mean_length_change: float
    us_per_tick: float
    estimator_us_per_tick: float
    navigator_us_per_tick: float
    rejected_readings: int
    filtered_ticks: int
    infeasible_ticks: int
    margin_max: float
    hold_ticks: int
    retreat_ticks: int
    health_rejecting: int
    health_inconsistent: int
    health_stuck_sensor: int
    health_biased_sensor: int
    health_actuator: int
    health_lockout: int
    reinits: int
    plant: str
    shape_error_rms: float | None
    shape_error_max: float | None
    body_error_p99: float | None
    body_error_max: float | None
