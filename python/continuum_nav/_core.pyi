"""Type stubs of the Rust extension module (crates/continuum-nav-py).

Bad input is a one-line ValueError naming the argument (out of range, non-finite, wrong shape) or
a TypeError (a bool, complex, masked or non-numeric value where a real is expected). Bounds:
1..100 segments; points_per_segment 1..10000; psp_per_segment 1..1000; segment length in
[1e-4, 100] m, tendon_offset in [1e-6, 100] m, radius <= 100 m, tendon_max <= length; tendon
states within (-length, length] per segment; gains, speeds, distances and variances <= 1e6;
goal/obstacle coordinates within +-1e6 m; world times within +-1e9 s; seeds in [0, 2**64).
"""

from os import PathLike
from typing import Any, Literal, Sequence, final, overload

import numpy as np
from numpy.typing import ArrayLike, NDArray

from continuum_nav.records import Health, Metrics

__version__: str
__all__ = [
    "ARRAY_FIELDS",
    "Controller",
    "GoalSequence",
    "HEALTH_FLAGS",
    "METHODS",
    "MultistageEKF",
    "Navigator",
    "PointCloud",
    "Robot",
    "Scenario",
    "Session",
    "SimResult",
    "SphereTracker",
    "Supervisor",
    "Spheres",
    "VoxelMap",
    "clearance",
    "electric_velocity",
    "magnetic_force",
    "spheres_at",
    "simulate",
    "__version__",
]
ARRAY_FIELDS: list[str]
HEALTH_FLAGS: list[str]
METHODS: list[str]

_F = NDArray[np.float64]
#: The navigation methods (``METHODS``).
_Method = Literal["guarded", "electric", "magnetic", "none"]
#: The estimator's initial state: the arc through the first tip readings, or straight.
_InitState = Literal["arc", "straight"]
_Acquisition = Literal["reacquire", "gated"]
#: The simulated plant.
_Plant = Literal["constant-curvature", "cosserat-static", "cosserat"]
#: Gain profiles: the chapter's equations as published, or with this project's additions.
_Profile = Literal["published", "project"]
#: How the obstacle task combines with the tip task: summed, or in the tip task's null space.
_Priority = Literal["sum", "nullspace"]

@final
class Robot:
    """A multi-segment tendon-driven continuum robot (constant-curvature kinematics)."""
    def __new__(cls, segments: Sequence[dict[str, float]]) -> Robot: ...
    @staticmethod
    def uniform(
        segments: int = 3,
        length: float = 0.1,
        tendon_offset: float = 0.01,
        radius: float = 0.012,
        tendon_min: float | None = None,
        tendon_max: float | None = None,
        rate_max: float | None = None,
    ) -> Robot:
        """N identical segments (1 <= N <= 100). Limits default to +-15 % of length and 20 % of
        length per second. Bounds: length in [1e-4, 100] m, tendon_offset in [1e-6, 100] m, radius
        in [0, 100] m, -length < tendon_min <= 0 <= tendon_max <= length, 0 < rate_max <= 1000
        lengths/s. Bad values are a ValueError naming the argument; a bool or a non-number a
        TypeError.
        """
    @property
    def n_segments(self) -> int:
        """Number of segments N."""
    @property
    def n_tendons(self) -> int:
        """Number of tendons, 3N (three per segment)."""
    @property
    def segments(self) -> list[dict[str, float]]:
        """Per-segment parameters as a list of dicts."""
    @property
    def lengths(self) -> _F:
        """(N,) nominal segment lengths \\[m\\]."""
    @property
    def radii(self) -> _F:
        """(N,) body radii \\[m\\]."""
    @property
    def tendon_limits(self) -> _F:
        """(3N, 2) tendon deviation limits, rows (min, max) \\[m\\]."""
    @property
    def rate_limits(self) -> _F:
        """(3N,) tendon rate limits \\[m/s\\]."""
    def config(self, q: ArrayLike) -> _F:
        """Configuration of every segment: (N, 3) rows [kappa (1/m), phi (rad), s (m)]."""
    def tendons(self, config: ArrayLike) -> _F:
        """Tendon deviations (3N,) realising a configuration (N, 3) [kappa, phi, s]."""
    def position(self, q: ArrayLike, sigma: float | ArrayLike) -> _F:
        """Position of body point(s) sigma in [0, N]: (3,) for a float, (M, 3) for an array."""
    def tangent(self, q: ArrayLike, sigma: float | ArrayLike) -> _F:
        """Backbone tangent(s) (unit, third column of R) at sigma: (3,) or (M, 3)."""
    def pose(self, q: ArrayLike, sigma: float | ArrayLike) -> _F:
        """Homogeneous pose(s) at sigma: (4, 4) or (M, 4, 4)."""
    def jacobian(self, q: ArrayLike, sigma: float | ArrayLike) -> _F:
        """Position Jacobian dp/dq at sigma: (3, 3N) or (M, 3, 3N)."""
    def pose_jacobian(self, q: ArrayLike, sigma: ArrayLike) -> tuple[_F, _F]:
        """Poses (M, 4, 4) and Jacobians (M, 3, 3N) at an array of sigmas, in one call."""
    def tips(self, q: ArrayLike) -> _F:
        """Tip position of every segment: (N, 3) for q (3N,), (T, N, 3) for q (T, 3N). Every state
        method takes tendon deviations within (-length, length] of their segment (the model's
        domain; ValueError outside it).
        """
    def backbone_sigmas(self, points_per_segment: int = 10) -> _F:
        """Body coordinates of the backbone sampler: N*points_per_segment + 1 values in [0, N]."""
    def backbone(self, q: ArrayLike, points_per_segment: int = 10) -> _F:
        """Backbone points: (M, 3) for q (3N,), (T, M, 3) for q (T, 3N), M = N*pps + 1."""
    def arc_lengths(self, q: ArrayLike) -> _F:
        """Arc lengths s_i (N,) for q (3N,), (T, N) for q (T, 3N) \\[m\\]."""
    def __eq__(self, other: object, /) -> bool: ...

@final
class MultistageEKF:
    """The multistage extended Kalman filter of Algorithm 1."""
    def __new__(
        cls,
        robot: Robot,
        dt: float = 0.01,
        process_noise: float | ArrayLike | None = None,
        measurement_noise: float | ArrayLike | None = None,
        threshold: float | None = None,
        *,
        initial_covariance: float | None = None,
        init_state: _InitState = "arc",
        outlier_gate: float | None = None,
        acquisition: _Acquisition = "reacquire",
        error_smoothing: float | None = None,
        all_segments: bool = False,
        clamp: bool = True,
        x0: ArrayLike | None = None,
        health: dict[str, Any] | None = None,
    ) -> MultistageEKF: ...
    def step(self, u: ArrayLike, y: ArrayLike) -> _F:
        """One tick: u (3N,) the rate applied over the last tick \\[m/s\\]; y (N, 3) tip readings \\[m\\]
        (a NaN row is a missing reading). Returns the new estimate (3N,).
        """
    @property
    def state(self) -> _F:
        """Estimated tendon deviations (3N,) \\[m\\]."""
    @state.setter
    def state(self, x: ArrayLike) -> None: ...
    @property
    def covariance(self) -> _F:
        """Covariance (3N, 3N) \\[m^2\\]; zero outside the active block."""
    @property
    def active_segments(self) -> int:
        """Segments in the estimate so far (Algorithm 1 adds one at a time): 1..N."""
    @property
    def ready(self) -> bool:
        """All segments in and the smoothed tip error below the threshold (latched until a lockout
        re-initialises the covariance); the navigator acts from then on.
        """
    @property
    def error(self) -> float:
        """Max over active tips of the smoothed tip residual \\[m\\] (inf before the first reading)."""
    @property
    def steps(self) -> int:
        """Number of `step` calls so far."""
    @property
    def join_steps(self) -> list[int]:
        """Step counts at which each segment joined."""
    @property
    def ready_step(self) -> int | None:
        """The step count at which the estimate became ready, None before."""
    @property
    def acquired(self) -> list[bool]:
        """Per segment: whether its tip's readings are gated yet (acquisition='reacquire': once the
        estimate met the threshold with it active; 'gated': always).
        """
    @property
    def rejected(self) -> int:
        """Readings rejected by the outlier gate."""
    @property
    def healthy(self) -> bool:
        """No health flag raised on the last step."""
    @property
    def trusted(self) -> bool:
        """Ready and healthy: the estimate may be navigated on (else the navigator's safe mode)."""
    @property
    def health(self) -> Health:
        """The health monitor: `flags` (name -> raised on the last step), `counts` (name -> steps
        raised), `reinits` (covariance re-initialisations after lockouts), `mean_nis` (mean NIS of
        the accepted readings over the window, NaN without any), `healthy`, `config`, and the
        isolation: `stuck_tendons` (3N flags: found stuck, held fixed), `excluded_sensors` (N
        flags: excluded from the update as biased), `unhandled` (a flag raised that isolation has
        not dealt with: safe mode), `actuator_model` (None, or the identified lag `tau` \\[s\\] and
        rate `cap` \\[m/s\\], inf: none; docs/faults.md).
        """
    def reset_health(self) -> None:
        """Drops the held health flags (stuck_sensor, biased_sensor, actuator) at once and forgets
        their evidence (after a fault was dealt with); they also drop by themselves `hold_ticks`
        ticks after their evidence clears.
        """
    def trials(
        self, centers: ArrayLike, seeds: Sequence[int], *, steps: int = 1000, noise: float = 0.001, amplitude: float = 0.0, period: float = 4.0
    ) -> dict[str, _F]:
        """Acquisition trials of copies of this filter (its settings and current estimate; this one
        is not advanced), run in Rust: trial i holds the robot at centers\\[i\\] (n, 3N) \\[m\\], or with
        amplitude > 0 swings tendon j as center_j + amplitude sin(2 pi t / period + 2 pi j / 3N),
        for steps ticks under tip noise of sigma noise \\[m\\] drawn from seeds\\[i\\] (n,). Returns a
        dict of (n,) arrays: final_tip_error (worst tip, estimate vs truth, at the end) \\[m\\],
        ready_step (first step count at which the filter was ready; -1: never), ready_at_end,
        reinits (re-initialisations after lockouts), rejected (readings the gate rejected).
        """

@final
class Supervisor:
    """One control tick with its fallback (see `continuum_nav_core::navigation::supervisor`): the
    navigator's command while the estimator trusts its estimate, else safe mode on the
    dead-reckoned state. The loop of `simulate` and of the ROS 2 navigator node.
    """

    def __new__(cls, q0: ArrayLike, dt: float) -> Supervisor: ...
    @property
    def dead_reckoned(self) -> _F:
        """The dead-reckoned tendon state (3N,) \\[m\\] (the estimate while it is trusted)."""
    def command(self, ekf: MultistageEKF, navigator: Navigator, obstacles: _Obstacles = None) -> tuple[_F, dict[str, Any]]:
        """This tick's command after `ekf.step(...)`: (rates (3N,) \\[m/s\\], info) as
        `Navigator.command_info`, whose "mode" says navigate, hold or retreat.
        """

@final
class SphereTracker:
    """Velocity estimates and memory of sensed spheres (see `continuum_nav_core::tracking`)."""
    def __new__(
        cls,
        memory: float | None = None,
        margin_rate: float | None = None,
        smoothing: float | None = None,
        position_smoothing: float | None = None,
        noise_sigmas: float | None = None,
        noise_floor: float | None = None,
        noise_window: int | None = None,
        speed_bound: float | None = None,
        velocity_window: int | None = None,
        cloud_link: float | None = None,
    ) -> SphereTracker: ...
    def update(self, spheres: ArrayLike, dt: float, keys: Sequence[int] | None = None) -> tuple[_F, _F, _F]:
        """One update `dt` \\[s\\] after the previous one with the sensed spheres (K, 4) rows x, y, z, r
        \\[m\\] and optionally one integer identity per sphere (matched by identity, else by nearest
        centre). Returns (spheres (M, 4), velocities (M, 3) \\[m/s\\], ages (M,) \\[s\\]): the K seen
        ones first, then the remembered ones (extrapolated, inflated, age > 0).
        """
    @property
    def speed_uncertainty(self) -> _F:
        """Bound on the error of each reported velocity along any direction after the last update
        (M,) \\[m/s\\] (pass it on as `Spheres(..., speed_uncertainty=...)`).
        """
    def track_cloud(self, cloud: PointCloud, dt: float) -> PointCloud:
        """The point cloud `cloud` sensed `dt` \\[s\\] after the previous one, returned with the
        motion of its points (velocity and its uncertainty per cluster, from successive clouds;
        unknown ones at the speed bound). A cloud already carrying motion passes unchanged.
        """
    def clear(self) -> None:
        """Forgets every track."""
    def __len__(self) -> int: ...
    @property
    def config(self) -> dict[str, float]:
        """The settings: memory, margin_rate, smoothing, position_smoothing, noise_sigmas,
        noise_floor, noise_window, speed_bound, velocity_window, cloud_link.
        """
    @property
    def noise(self) -> _F:
        """Estimated detection noise sigma_n of each track after the last update (M,) \\[m\\]."""

@final
class VoxelMap:
    """A sparse log-odds voxel map fused from depth frames (`[sensor.map]`'s settings as a dict;
    `enabled` is the scenario's switch and means nothing here). See docs/point-clouds.md.
    """
    def __new__(cls, config: dict[str, Any] | None = None) -> VoxelMap: ...
    def integrate(self, frames: list[dict[str, Any]], body: ArrayLike, t: float) -> dict[str, int]:
        """Fuses one frame per camera taken at time `t` \\[s\\] with the robot's `body`, (K, 4) balls
        x, y, z, r \\[m\\] along the backbone a few mm apart (the estimated body grown by its
        error), and returns what the integration did (counts). Each frame is a dict: `depth` (H,
        W) depths along the optical axis \\[m\\] (REP 118: NaN, 0, -inf no reading; +inf nothing),
        `position` (3,) \\[m\\] and `orientation` `[w, x, y, z]` of the optical frame (x right, y
        down, z forward) in the world, `fx`, `fy`, `cx`, `cy` \\[px\\] as in a CameraInfo's `K`,
        `max_range` \\[m\\], optional `grow` \\[m\\]: readings within that of the body are the robot's
        own. The same cameras come in the same order every call (a camera's image size may
        change).
        """
    @property
    def cloud(self) -> PointCloud:
        """The obstacles of the last integration: occupied and unknown cell centres within `range`
        of the body, with their motion (what the navigator takes).
        """
    def closest(self, p: ArrayLike) -> tuple[float, _F]:
        """The closest occupied or unknown point of the last cloud to `p` (3,) \\[m\\]: (distance \\[m\\],
        the point (3,)); (inf, zeros) when the cloud is empty.
        """
    @property
    def counts(self) -> tuple[int, int]:
        """(occupied, unknown) cells stored."""
    @property
    def memory_bytes(self) -> int:
        """Bytes the cell table holds."""
    @property
    def config(self) -> dict[str, Any]:
        """The map's settings as a dict (the `[sensor.map]` keys)."""

@final
class Spheres:
    """Spherical obstacles: (K, 4) rows x, y, z, r \\[m\\], optionally with (K, 3) centre velocities
    \\[m/s\\] and (K,) bounds on their error along any direction \\[m/s\\] (used by the safety
    filter, which takes the worst case; zero when not given).
    """
    def __new__(cls, spheres: ArrayLike, velocities: ArrayLike | None = None, speed_uncertainty: ArrayLike | None = None) -> Spheres: ...
    @property
    def speed_uncertainty(self) -> _F:
        """(K,) bounds on the velocities' error \\[m/s\\]."""
    @property
    def array(self) -> _F:
        """(K, 4) array."""
    @property
    def velocities(self) -> _F:
        """(K, 3) centre velocities \\[m/s\\]."""
    def __len__(self) -> int: ...

@final
class PointCloud:
    """Obstacle points, e.g. sampled surfaces: (M, 3) \\[m\\], indexed (k-d tree) once on
    construction so that every navigator tick queries it in O(log M); `voxel_size` \\[m\\] keeps
    one point per occupied voxel (its centre), which moves the cloud's surface by at most
    `clearance_error` = sqrt(3) voxel_size / 2 (the safety filter widens its margin by it).
    """
    def __new__(cls, points: ArrayLike, voxel_size: float | None = None) -> PointCloud: ...
    @property
    def motion(self) -> tuple[_F, _F] | None:
        """(M, 3) velocity of each point \\[m/s\\] and (M,) the bound on its error \\[m/s\\], or None
        for a cloud without motion (see `SphereTracker.track_cloud`).
        """
    @property
    def points(self) -> _F:
        """(M, 3) array (after down-sampling)."""
    @property
    def clearance_error(self) -> float:
        """Bound \\[m\\] on how much closer the sensed surface may be than the kept points (0 unless
        down-sampled).
        """
    def unseen_surface(self, at: ArrayLike) -> _F:
        """How much closer than the nearest kept point the sampled surface may be at each of `at`
        (M, 3) points \\[m\\] ((M,) array): a third of the local spacing times sqrt(3) plus
        `clearance_error`, the bound the navigator keeps beside its margin.
        """
    def __len__(self) -> int: ...

_Obstacles = Spheres | PointCloud | Sequence[Spheres | PointCloud] | None

@final
class Navigator:
    """The reactive navigator: attraction at the tip plus electric or magnetic repulsion."""
    def __new__(
        cls,
        robot: Robot,
        method: str | None = None,
        goal: ArrayLike | None = None,
        dt: float = 0.01,
        *,
        profile: _Profile = ...,
        priority: _Priority = ...,
        **gains: Any,
    ) -> Navigator: ...
    @property
    def goal(self) -> _F:
        """Goal of the tip (3,) \\[m\\]."""
    @goal.setter
    def goal(self, g: ArrayLike) -> None: ...
    @property
    def goal_velocity(self) -> _F:
        """Velocity of the goal (3,) \\[m/s\\], fed forward when `feedforward` is on."""
    @goal_velocity.setter
    def goal_velocity(self, g: ArrayLike) -> None: ...
    @property
    def method(self) -> _Method:
        """The navigation method: "guarded", "electric", "magnetic" or "none"."""
    @property
    def gains(self) -> dict[str, Any]:
        """The navigator's settings as a dict (the [navigator] keys)."""
    @property
    def psp_sigmas(self) -> _F:
        """Body coordinates of the points subjected to potentials."""
    def command(self, q: ArrayLike, obstacles: _Obstacles = None) -> _F:
        """Tendon rates (3N,) \\[m/s\\] for the state q among obstacles (Spheres, PointCloud, a list, None)."""
    def command_info(self, q: ArrayLike, obstacles: _Obstacles = None) -> tuple[_F, dict[str, Any]]:
        """Like `command`, plus a dict: mode ("navigate"; safe mode: "hold" or "retreat"), v_goal,
        v_obs (3,), contact (sigma, body, surface, clearance) or None, filtered (the safety filter
        acted), infeasible, barriers, escaping, margin \\[m\\] (the rows' margin this tick).
        """
    def safe_command_info(self, q: ArrayLike, obstacles: _Obstacles = None) -> tuple[_F, dict[str, Any]]:
        """Safe mode (docs/safety.md "Safe mode"), for a tick on which the estimate is not trusted:
        `q` the dead-reckoned state (the last trusted estimate integrated with the commands
        since). Zero rates while nothing is near ("hold"); else the body backs away through the
        safety filter, tip task off ("retreat"). Returns (rates (3N,), info) as `command_info`.
        """
    @property
    def frozen(self) -> list[bool]:
        """The tendons held fixed (3N flags; all false: none): the navigator plans without their
        columns and commands them exactly 0 (the supervisor sets them from the estimator's stuck
        tendons).
        """
    def set_frozen(self, frozen: Sequence[bool]) -> None:
        """Holds the `frozen` tendons (a sequence of 3N booleans, or empty: none) fixed from the next
        command on: their columns leave every Jacobian the command is planned with (tip task,
        avoidance, retreat, escape plans), their rates are 0.
        """

@final
class Scenario:
    """A scenario (the TOML file format), validated."""
    @staticmethod
    def from_toml(source: str | PathLike[str]) -> Scenario:
        """From TOML text, or from the path of a TOML file."""
    @staticmethod
    def from_json(text: str) -> Scenario:
        """From JSON text (the plain-data form)."""
    @staticmethod
    def from_file(source: str | PathLike[str]) -> Scenario:
        """From a scenario file, TOML or JSON (by its first character), or from such text."""
    @staticmethod
    def from_dict(d: dict[str, Any]) -> Scenario:
        """From a dict with the keys of the TOML format."""
    def to_json(self) -> str:
        """The scenario as JSON text (the keys of the scenario files, docs/scenario-format.md)."""
    def to_toml(self) -> str:
        """The scenario as TOML text (a scenario file that `Scenario.from_toml` reads back)."""
    def to_dict(self) -> dict[str, Any]:
        """Plain dict with every key, defaults filled in."""
    @property
    def name(self) -> str:
        """The scenario's name."""
    @property
    def description(self) -> str:
        """The scenario's one-line description."""
    @property
    def dt(self) -> float:
        """Tick length \\[s\\]."""
    @property
    def duration(self) -> float:
        """Simulated time \\[s\\] (a run may stop earlier with `stop_at_goal`)."""
    @property
    def seed(self) -> int:
        """Seed of the sensor noise."""
    @property
    def method(self) -> _Method:
        """The navigator's method: "guarded", "electric", "magnetic" or "none"."""
    @property
    def plant(self) -> _Plant:
        """The simulated plant: "constant-curvature" or "cosserat"."""
    @property
    def goal_tolerance(self) -> float:
        """Tip distance that counts as reaching a position goal \\[m\\]."""
    @property
    def measurement_variance(self) -> float:
        """The estimator's measurement variance R \\[m^2\\]: `estimator.measurement_noise`, or the
        tip sensor's noise squared when unset."""
    @property
    def n_ticks(self) -> int:
        """Number of ticks a full run has."""
    def robot(self) -> Robot:
        """The scenario's robot (built from its `[robot]` table)."""
    def goal_sequence(self) -> GoalSequence:
        """The scenario's goal sequence, at its start."""
    def estimator(self) -> MultistageEKF:
        """The scenario's estimator (its `[estimator]` table, the sensor noise and initial estimate)."""
    def navigator(self) -> Navigator:
        """The scenario's navigator (its `[navigator]` table), heading for the first goal."""
    def __eq__(self, other: object, /) -> bool: ...

@final
class GoalSequence:
    """The goal sequence of a scenario (its `[[goals]]`), stepped by the caller: for loops that run
    outside `simulate` (the ROS 2 sim node, the Cosserat plant, the live view).
    """
    def target(self, t: float) -> tuple[_F, _F]:
        """Position (3,) [m] and velocity (3,) [m/s] of the active goal at time t [s]."""
    def advance(self, t: float, tip_error: float, tolerance: float) -> None:
        """Records this tick's tip error [m] and moves on to the next goal when due."""
    def finished(self, t: float) -> bool:
        """Whether the run may stop: on the last goal, reached and held."""
    @property
    def index(self) -> int:
        """Index of the active goal."""
    @property
    def reached(self) -> list[float | None]:
        """For every goal, the time [s] it was first reached (position goals), or None."""

def magnetic_force(
    r_o: ArrayLike, l_a: ArrayLike, c: float = 1.0, rb: float = 0.04, collinear_tol: float = 0.02, prefer: ArrayLike | None = None
) -> _F:
    """The magnetic force of eq. 11.18 with shadow current l_o = -l_a (eq. 11.20) and the
    90-degree special case; r_o: obstacle relative to the robot point (3,), l_a: unit tangent.
    """
def electric_velocity(rho: float, away: ArrayLike, eta: float = 1.0, rho0: float = 0.04, max_speed: float = ...) -> _F:
    """Electric repulsive velocity of eq. 11.12 at clearance rho along the unit vector `away`."""
@final
class SimResult:
    """A simulated run: T ticks, N segments, K spheres of the scenario."""
    @property
    def t(self) -> _F:
        """(T,) time \\[s\\]."""
    @property
    def q_true(self) -> _F:
        """(T, 3N) true tendon deviations \\[m\\] at the start of each tick."""
    @property
    def q_est(self) -> _F:
        """(T, 3N) estimated tendon deviations \\[m\\] after the tick's EKF step."""
    @property
    def commands(self) -> _F:
        """(T, 3N) tendon rates u_k \\[m/s\\] applied during the tick."""
    @property
    def measurements(self) -> _F:
        """(T, N, 3) tip sensor readings \\[m\\]; a NaN row is a missing reading."""
    @property
    def tips_true(self) -> _F:
        """(T, N, 3) true tip positions \\[m\\]."""
    @property
    def tips_est(self) -> _F:
        """(T, N, 3) estimated tip positions \\[m\\]."""
    @property
    def goals(self) -> _F:
        """(T, 3) active goal \\[m\\]."""
    @property
    def spheres(self) -> _F:
        """(T, K, 4) obstacle spheres (x, y, z, r) \\[m\\], ground truth."""
    @property
    def clearance(self) -> _F:
        """(T,) least body clearance \\[m\\] on the true state (+inf without obstacles); always kept."""
    @property
    def tip_error(self) -> _F:
        """(T,) |p_tip(q_true) - goal| \\[m\\]."""
    @property
    def ready(self) -> NDArray[np.bool_]:
        """(T,) whether the estimator had converged (navigation active)."""
    @property
    def active_segments(self) -> NDArray[np.uint32]:
        """(T,) number of segments in the estimate."""
    @property
    def mode(self) -> NDArray[np.uint8]:
        """(T,) navigator mode: 0 navigate, 1 hold, 2 retreat (safe mode, docs/safety.md)."""
    @property
    def healthy(self) -> NDArray[np.bool_]:
        """(T,) no estimator health flag raised."""
    @property
    def margin(self) -> _F:
        """(T,) margin the safety filter's rows kept \\[m\\]: `barrier_margin`, or the estimate's 3-sigma
        backbone error when larger (docs/safety.md item 4); NaN without an estimate.
        """
    @property
    def metrics(self) -> Metrics:
        """The scalar metrics (docs/design.md "Metrics")."""
    @property
    def scenario(self) -> Scenario:
        """The scenario that ran (with the method and seed actually used)."""
    @property
    def method(self) -> _Method:
        """The navigation method of the run."""
    @property
    def seed(self) -> int:
        """The seed of the sensor noise of the run."""
    @property
    def recorded(self) -> bool:
        """Whether every array was recorded (else only `clearance`)."""
    @property
    def n_ticks(self) -> int:
        """Number of ticks simulated (T)."""
    @property
    def robot(self) -> Robot:
        """The robot of the scenario."""

@final
class Session:
    """A closed-loop run stepped from Python (the live view, a Python plant, a notebook)."""
    def __new__(
        cls, scenario: Scenario, method: str | None = None, seed: int | None = None, record: bool = True, plant: Any | None = None
    ) -> Session: ...
    def step(self) -> bool:
        """One tick; returns whether a tick is left."""
    @overload
    def advance(self, ticks: int, history: Literal[False] = False) -> int:
        """Up to `ticks` ticks (fewer when the run ends); returns how many ran. With `history`,
        returns instead a dict of the ticks run: t (T,), clearance (T,), tip_error (T,),
        commands (T, 3N).
        """
    @overload
    def advance(self, ticks: int, history: Literal[True]) -> dict[str, _F]:
        """Up to `ticks` ticks (fewer when the run ends); returns how many ran. With `history`,
        returns instead a dict of the ticks run: t (T,), clearance (T,), tip_error (T,),
        commands (T, 3N).
        """
    def run(self) -> SimResult:
        """Runs the remaining ticks; returns the result of the whole run."""
    def result(self) -> SimResult:
        """The result of the ticks run so far (the recorded arrays are handed over: a later call
        returns the ticks after this one).
        """
    def metrics(self) -> Metrics:
        """The metrics of the ticks run so far (the keys of `SimResult.metrics`)."""
    @property
    def done(self) -> bool:
        """No tick left (the duration is over, or the goals were reached and held with stop_at_goal)."""
    @property
    def tick(self) -> int:
        """Ticks run so far."""
    @property
    def t(self) -> float:
        """Time of the next tick \\[s\\]."""
    @property
    def dt(self) -> float:
        """Control period \\[s\\]."""
    @property
    def plant(self) -> str:
        """The plant's name ("constant-curvature", "cosserat", ...)."""
    @property
    def scenario(self) -> Scenario:
        """The scenario that runs (method and seed applied)."""
    @property
    def navigator(self) -> dict[str, Any]:
        """The navigator's settings now: the [navigator] keys, method included."""
    @property
    def sensor(self) -> dict[str, Any]:
        """The [sensor] settings now."""
    @property
    def psp_sigmas(self) -> list[float]:
        """Body coordinates of the navigator's potential surface points (PSPs)."""
    @property
    def robot(self) -> Robot:
        """The robot."""
    def state(self) -> dict[str, Any]:
        """The state after the last tick, for drawing: t [s], tick, q_true (3N,) [m] (as the plant
        measures it, after the last tick's motion), q_est (3N,), readings (N, 3) of the last tick
        (NaN rows missing), tips_true (N, 3) of the last tick, spheres (K, 4) true, seen_spheres
        (K', 4) and cloud (M, 3) as the controller saw them, goal (3,), command (3N,) [m/s],
        info (the navigator's command info, None before the first tick), ready, active_segments,
        healthy, actuator (the health monitor's flag), stuck_tendons (3N bools: the columns found
        stuck, latched), clearance [m] and tip_error [m] of the last tick.
        """
    def place_obstacle(self, k: int, center: ArrayLike | None = None) -> None:
        """Puts sphere `k` at `center` (3,) [m] from the next tick on (its scripted motion stops);
        None gives it back its motion.
        """
    def restore_obstacles(self) -> None:
        """Gives every sphere back its scripted motion."""
    def set_goal(self, goal: ArrayLike | None = None) -> None:
        """Holds the goal at `goal` (3,) [m] from the next tick on; None follows the scenario's
        goals again.
        """
    def set_navigator(self, method: str | None = None, **gains: Any) -> None:
        """Replaces the navigator: `method` (default: the current one) and the [navigator] keys as
        keywords (the others keep the scenario's values). Validated; on an error the old
        navigator stays.
        """
    def set_sensor(self, **keys: Any) -> None:
        """Changes `[sensor]` keys (noise, dropout, outlier_rate, outlier_scale, obstacle_range,
        obstacle_noise, ...) from the next tick on; validated, named on an error.
        """
    def observe(self) -> dict[str, Any]:
        """The world half alone, for a controller elsewhere (the ROS 2 sim node): what the sensors
        report this tick, as a dict t [s], readings (N, 3) [m] (NaN rows missing), spheres
        (K', 4) seen, points (M, 3) seen, goal (3,), goal_velocity (3,). Then `apply(u)`.
        """
    def apply(self, u: ArrayLike | None = None) -> bool:
        """Applies the tendon rates `u` (3N,) [m/s] of an external controller to the observed tick
        (judged without an estimate), each clipped to its segment's rate limit (an external
        command is not trusted to respect it); None: no command arrived (zero rates). Returns
        whether a tick is left.
        """

@final
class Controller:
    """Estimator, sphere tracker, supervisor and navigator of a scenario, stepped once per tick:
    the same objects, in the same order, as in `Session.step`.
    """
    def __new__(cls, scenario: Scenario, method: str | None = None) -> Controller: ...
    def tick(
        self, y: ArrayLike, obstacles: Spheres | PointCloud | Sequence[Spheres | PointCloud] | None = None, goal: ArrayLike | None = None, goal_velocity: ArrayLike | None = None
    ) -> tuple[_F, dict[str, Any]]:
        """One tick: readings `y` (N, 3) [m] (NaN rows missing), the sensed `obstacles` (Spheres,
        PointCloud, a list of them, or None), the goal (3,) [m] and its velocity (3,) [m/s]
        (default: the current goal, at rest). Returns (u (3N,) [m/s], command info).
        """
    @property
    def state(self) -> _F:
        """Estimated tendon deviations (3N,) [m]."""
    @property
    def command(self) -> _F:
        """The command of the last tick (3N,) [m/s]."""
    @property
    def ready(self) -> bool:
        """The estimate has converged over every segment."""
    @property
    def healthy(self) -> bool:
        """No health flag is raised."""
    @property
    def active_segments(self) -> int:
        """Segments in the estimate."""
    @property
    def goal(self) -> _F:
        """The navigator's goal [m]."""
    @property
    def navigator(self) -> dict[str, Any]:
        """The navigator's settings (the [navigator] keys, method included)."""
    @property
    def health(self) -> Health:
        """The estimator's health report (flags, counts, re-initialisations)."""
    def reset_health(self) -> None:
        """Clears the estimator's health flags and their evidence (the estimate is kept)."""
    def set_navigator(self, method: str | None = None, **gains: Any) -> None:
        """Replaces the navigator: `method` (default: the current one) and [navigator] keys as
        keywords (the others keep their values); validated, the old one stays on an error.
        """

def simulate(scenario: Scenario, method: str | None = None, seed: int | None = None, record: bool = True) -> SimResult:
    """Runs a scenario in Rust (no per-tick FFI, the GIL released); `record=False` keeps only the
    metrics and the clearance series (sweeps).
    """
def spheres_at(obstacles: Scenario | Sequence[dict[str, Any]], t: ArrayLike) -> _F:
    """Spheres of the world at times `t` \\[s\\]: (T, K, 4) rows x, y, z, r \\[m\\]. `obstacles`: a
    Scenario or a list of `[[obstacles]]` dicts (static, waypoints or sinusoid).
    """
def clearance(robot: Robot, q: ArrayLike, spheres: ArrayLike, points_per_segment: int = 20, refine: bool = True) -> float | _F:
    """Least body clearance \\[m\\] of state(s) `q` (3N,) or (T, 3N) to `spheres` (K, 4): body points at
    `points_per_segment` samples per segment, refined on the continuous backbone when `refine`.
    """
