//! Scenario files: the robot, timing, sensors, estimator, navigator, goals and obstacles of one
//! simulated experiment. Parsed from TOML or JSON with `deny_unknown_fields`, so that a misspelt
//! key is an error naming it and the keys that were expected; then validated value by value.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::kinematics::{Robot, Segment};

fn default_dt() -> f64 {
    0.01
}
fn default_length() -> f64 {
    0.1
}
fn default_offset() -> f64 {
    0.01
}
fn default_radius() -> f64 {
    0.012
}
fn default_segments() -> usize {
    3
}

/// `[robot]`: N uniform segments, optionally overridden per segment by `[[robot.segment]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    #[serde(default = "default_segments")]
    pub segments: usize,
    #[serde(default = "default_length")]
    pub length: f64,
    #[serde(default = "default_offset")]
    pub tendon_offset: f64,
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Tendon deviation limits [m]; default +-15 % of length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_max: Option<f64>,
    /// Tendon rate limit [m/s]; default 20 % of length per second.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_max: Option<f64>,
    /// Explicit per-segment parameters (overrides the uniform ones and `segments`).
    #[serde(default, skip_serializing_if = "Vec::is_empty", rename = "segment")]
    pub segment: Vec<Segment>,
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec {
            segments: 3,
            length: 0.1,
            tendon_offset: 0.01,
            radius: 0.012,
            tendon_min: None,
            tendon_max: None,
            rate_max: None,
            segment: Vec::new(),
        }
    }
}

impl RobotSpec {
    pub fn build(&self) -> Result<Robot> {
        let wrap = |e: Error| Error::Scenario(format!("robot.{e}"));
        if !self.segment.is_empty() {
            return Robot::new(self.segment.clone()).map_err(wrap);
        }
        if self.segments == 0 {
            return Err(Error::Scenario("robot.segments: expected a positive number of segments, got 0".into()));
        }
        let mut seg = Segment::new(self.length, self.tendon_offset, self.radius);
        if let Some(v) = self.tendon_min {
            seg.tendon_min = v;
        }
        if let Some(v) = self.tendon_max {
            seg.tendon_max = v;
        }
        if let Some(v) = self.rate_max {
            seg.rate_max = v;
        }
        Robot::new(vec![seg; self.segments]).map_err(wrap)
    }
}

/// `[initial]`: where the true robot and the estimate start.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// True tendon state at t = 0 (3N values); default straight (zeros).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub q: Vec<f64>,
    /// Initial estimate of segment 1 (and of the others before they join); default straight.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub q_estimate: Vec<f64>,
}

/// How the obstacle sensor reports what it sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleModel {
    /// Whole spheres (centre and radius) once any part is within range.
    #[default]
    Spheres,
    /// Points sampled on the visible part of each sphere's surface.
    Points,
}

fn default_noise() -> f64 {
    1e-3
}
fn default_range() -> f64 {
    0.08
}
fn default_points() -> usize {
    64
}
fn default_outlier_scale() -> f64 {
    0.02
}

/// `[sensor]`: the tip position sensors and the obstacle sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// Standard deviation of each tip-position coordinate [m].
    #[serde(default = "default_noise")]
    pub noise: f64,
    /// Probability that a tip reading is missing in a tick.
    #[serde(default)]
    pub dropout: f64,
    /// Probability that a tip reading is an outlier.
    #[serde(default)]
    pub outlier_rate: f64,
    /// Standard deviation of an outlier's error [m].
    #[serde(default = "default_outlier_scale")]
    pub outlier_scale: f64,
    /// Obstacles are seen when their surface is within this distance of the body surface [m].
    #[serde(default = "default_range")]
    pub obstacle_range: f64,
    #[serde(default)]
    pub obstacle_model: ObstacleModel,
    /// Surface points per sphere for `obstacle_model = "points"`.
    #[serde(default = "default_points")]
    pub points_per_obstacle: usize,
    /// Standard deviation of the obstacle sensor's position error [m].
    #[serde(default)]
    pub obstacle_noise: f64,
}

impl Default for SensorSpec {
    fn default() -> Self {
        SensorSpec {
            noise: default_noise(),
            dropout: 0.0,
            outlier_rate: 0.0,
            outlier_scale: default_outlier_scale(),
            obstacle_range: default_range(),
            obstacle_model: ObstacleModel::Spheres,
            points_per_obstacle: default_points(),
            obstacle_noise: 0.0,
        }
    }
}

/// How a segment that joins the estimate is initialised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum InitState {
    /// The closed-form single arc through its measured tip, from the estimated base frame.
    #[default]
    Arc,
    /// Straight, nominal length (whatever `initial.q_estimate` says for it).
    Straight,
}

/// `[estimator]`: the multistage EKF.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EstimatorSpec {
    /// Process noise variance per tendon per tick [m^2].
    #[serde(default = "EstimatorSpec::default_q")]
    pub process_noise: f64,
    /// Measurement noise variance per coordinate [m^2]; default: the sensor noise squared.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measurement_noise: Option<f64>,
    /// Tip-error threshold delta of Algorithm 1 [m].
    #[serde(default = "EstimatorSpec::default_threshold")]
    pub threshold: f64,
    /// Initial variance of a joining segment's tendon states [m^2].
    #[serde(default = "EstimatorSpec::default_p0")]
    pub initial_covariance: f64,
    #[serde(default)]
    pub init_state: InitState,
    /// Innovations whose normalised squared size exceeds this are rejected (chi-square gate);
    /// 0 disables the gate.
    #[serde(default = "EstimatorSpec::default_gate")]
    pub outlier_gate: f64,
    /// Weight of the previous value in the exponentially smoothed tip error.
    #[serde(default = "EstimatorSpec::default_smoothing")]
    pub error_smoothing: f64,
    /// Every segment active from the first step (the plain EKF).
    #[serde(default)]
    pub all_segments: bool,
}

impl EstimatorSpec {
    fn default_q() -> f64 {
        1e-10
    }
    fn default_threshold() -> f64 {
        2e-3
    }
    fn default_p0() -> f64 {
        1e-4
    }
    fn default_gate() -> f64 {
        30.0
    }
    fn default_smoothing() -> f64 {
        0.95
    }
}

impl Default for EstimatorSpec {
    fn default() -> Self {
        EstimatorSpec {
            process_noise: Self::default_q(),
            measurement_noise: None,
            threshold: Self::default_threshold(),
            initial_covariance: Self::default_p0(),
            init_state: InitState::Arc,
            outlier_gate: Self::default_gate(),
            error_smoothing: Self::default_smoothing(),
            all_segments: false,
        }
    }
}

/// Repulsion method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Points subjected to potentials, eq. 11.12.
    Electric,
    /// Artificial current along the backbone with a shadow current on the obstacle, eq. 11.18.
    #[default]
    Magnetic,
    /// Attraction only (for estimation experiments and baselines).
    None,
}

impl Method {
    pub fn parse(s: &str) -> Result<Method> {
        match s {
            "electric" => Ok(Method::Electric),
            "magnetic" => Ok(Method::Magnetic),
            "none" => Ok(Method::None),
            other => Err(crate::error::invalid("method", "one of \"electric\", \"magnetic\", \"none\"", format!("{other:?}"))),
        }
    }
    pub fn name(&self) -> &'static str {
        match self {
            Method::Electric => "electric",
            Method::Magnetic => "magnetic",
            Method::None => "none",
        }
    }
}

/// How the repulsive tendon rates combine with the attractive ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Priority {
    /// The chapter's eq. 11.14: `u = J_e^+ v_goal + J_a^+ v_obs`.
    #[default]
    Sum,
    /// Repulsion projected into the null space of the tip task,
    /// `u = J_e^+ v_goal + (I - J_e^+ J_e) J_a^+ v_obs`: the body dodges with its redundancy while
    /// the tip keeps heading for the goal (the safety filter still bounds the approach).
    Nullspace,
}

/// `[navigator]`: the gains of section 11.3, tuned for the default robot at dt = 0.01 s.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NavigatorSpec {
    pub method: Method,
    pub priority: Priority,
    /// Attractive gain k of eq. 11.11 [1/s].
    pub gain: f64,
    /// Largest attractive tip speed [m/s].
    pub max_tip_speed: f64,
    /// Electric gain eta of eq. 11.12 [m^4/s].
    pub eta: f64,
    /// Electric influence distance rho_0 [m].
    pub rho0: f64,
    /// Points subjected to potentials per segment.
    pub psp_per_segment: usize,
    /// Magnetic gain c of eq. 11.18 [m^4/s].
    pub c: f64,
    /// Magnetic influence distance r_b of eq. 11.26 [m].
    pub rb: f64,
    /// Largest repulsive speed [m/s].
    pub max_repulsive_speed: f64,
    /// Sine of the angle between r_o and l_a below which the 90-degree shadow current is used.
    pub collinear_tol: f64,
    /// Damping of the pseudo-inverses near singularities [m].
    pub damping: f64,
    /// Safety filter: below this clearance [m] the command may not move the closest body point
    /// toward the obstacle faster than `barrier_rate * (clearance - barrier_margin)`; 0 disables.
    pub barrier_distance: f64,
    pub barrier_margin: f64,
    pub barrier_rate: f64,
    /// Feed the goal's velocity forward (for moving goals).
    pub feedforward: bool,
}

impl Default for NavigatorSpec {
    fn default() -> Self {
        NavigatorSpec {
            method: Method::Magnetic,
            priority: Priority::Sum,
            gain: 3.0,
            max_tip_speed: 0.08,
            eta: 2e-6,
            rho0: 0.04,
            psp_per_segment: 5,
            c: 2e-6,
            rb: 0.04,
            max_repulsive_speed: 0.05,
            collinear_tol: 0.02,
            damping: 0.002,
            barrier_distance: 0.02,
            barrier_margin: 0.004,
            barrier_rate: 2.0,
            feedforward: true,
        }
    }
}

/// A circular goal trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleSpec {
    pub center: [f64; 3],
    pub radius: f64,
    /// Seconds per revolution (negative: clockwise about `normal`).
    pub period: f64,
    #[serde(default = "CircleSpec::default_normal")]
    pub normal: [f64; 3],
    /// Angle at the start of this goal [rad].
    #[serde(default)]
    pub phase: f64,
}

impl CircleSpec {
    fn default_normal() -> [f64; 3] {
        [0.0, 0.0, 1.0]
    }
}

/// `[[goals]]`: one goal of the sequence. Exactly one of `position` and `circle`. The sequence
/// moves on when `duration` has passed since this goal began, or `hold` seconds after the tip first
/// came within `goal_tolerance` of it; the last goal stays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub circle: Option<CircleSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hold: Option<f64>,
}

/// How a moving sphere goes through its waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PathMode {
    /// Stop at the last waypoint.
    #[default]
    Once,
    /// Back to the first waypoint and again.
    Loop,
    /// Back and forth.
    Pingpong,
}

/// Sinusoidal motion about the centre: `center + amplitude * sin(2 pi t / period + phase)`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinusoidSpec {
    pub amplitude: [f64; 3],
    pub period: f64,
    #[serde(default)]
    pub phase: f64,
}

/// `[[obstacles]]`: a sphere, static, along waypoints at a speed, or on a sinusoid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    pub center: [f64; 3],
    pub radius: f64,
    /// Further points visited after `center`, at `speed`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub waypoints: Vec<[f64; 3]>,
    /// Speed along the waypoints [m/s].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed: Option<f64>,
    #[serde(default)]
    pub path: PathMode,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sinusoid: Option<SinusoidSpec>,
    /// Motion starts at this time [s].
    #[serde(default)]
    pub start: f64,
}


/// Which plant the closed loop drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlantModel {
    /// The estimator's own model: `q += dt*u`, exact constant-curvature arcs (Rust, fast).
    #[default]
    ConstantCurvature,
    /// A Cosserat-rod tendon-driven robot (PyElastica, the optional `physics` extra; slow path).
    Cosserat,
}

impl PlantModel {
    pub fn name(&self) -> &'static str {
        match self {
            PlantModel::ConstantCurvature => "constant-curvature",
            PlantModel::Cosserat => "cosserat",
        }
    }
}

/// `[plant]`: the simulated robot. The material keys are used by the Cosserat plant only.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    pub model: PlantModel,
    /// Young's modulus of the rod [Pa].
    pub youngs_modulus: f64,
    /// Poisson ratio (shear modulus `E / (2 (1 + nu))`).
    pub poisson_ratio: f64,
    /// Density of the rod [kg/m^3].
    pub density: f64,
    /// Radius of the rod's cross-section [m]; 0: each segment's body radius.
    pub rod_radius: f64,
    /// Linear damping constant of the rod [1/s].
    pub damping: f64,
    /// Gravity along -z on or off.
    pub gravity: bool,
    /// Rod elements per segment.
    pub elements_per_segment: usize,
    /// Gain of the low-level tendon length controller: tension per metre of length error [N/m].
    pub tension_gain: f64,
    /// Largest tendon tension [N].
    pub max_tension: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec {
            model: PlantModel::ConstantCurvature,
            youngs_modulus: 1e7,
            poisson_ratio: 0.5,
            density: 1100.0,
            rod_radius: 0.0,
            damping: 2.0,
            gravity: true,
            elements_per_segment: 20,
            tension_gain: 2000.0,
            max_tension: 50.0,
        }
    }
}

impl PlantSpec {
    pub fn validate(&self) -> Result<()> {
        check_pos("plant.youngs_modulus", self.youngs_modulus)?;
        if !(self.poisson_ratio.is_finite() && (0.0..=0.5).contains(&self.poisson_ratio)) {
            return Err(scenario_err("plant.poisson_ratio", "a number in [0, 0.5]", self.poisson_ratio));
        }
        check_pos("plant.density", self.density)?;
        check_nonneg("plant.rod_radius", self.rod_radius)?;
        check_nonneg("plant.damping", self.damping)?;
        if !(2..=1000).contains(&self.elements_per_segment) {
            return Err(scenario_err("plant.elements_per_segment", "a count in [2, 1000]", self.elements_per_segment));
        }
        check_nonneg("plant.tension_gain", self.tension_gain)?;
        check_pos("plant.max_tension", self.max_tension)?;
        Ok(())
    }
}

fn default_duration() -> f64 {
    10.0
}
fn default_tolerance() -> f64 {
    5e-3
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Tick length [s].
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulated time [s].
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Seed of the sensor noise (overridden by `simulate(seed=...)`).
    #[serde(default)]
    pub seed: u64,
    /// Tip distance below which a goal counts as reached [m].
    #[serde(default = "default_tolerance")]
    pub goal_tolerance: f64,
    /// Stop the run once the last goal is reached and held for `hold` (or at once).
    #[serde(default)]
    pub stop_at_goal: bool,
    #[serde(default)]
    pub robot: RobotSpec,
    #[serde(default)]
    pub initial: InitialSpec,
    #[serde(default)]
    pub sensor: SensorSpec,
    #[serde(default)]
    pub estimator: EstimatorSpec,
    #[serde(default)]
    pub navigator: NavigatorSpec,
    #[serde(default)]
    pub plant: PlantSpec,
    pub goals: Vec<GoalSpec>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
}

fn scenario_err(key: &str, expected: &str, got: impl std::fmt::Display) -> Error {
    Error::Scenario(format!("{key}: expected {expected}, got {got}"))
}

fn check_pos(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(scenario_err(key, "a positive finite number", v))
    }
}

fn check_nonneg(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(scenario_err(key, "a non-negative finite number", v))
    }
}

fn check_prob(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(scenario_err(key, "a probability in [0, 1]", v))
    }
}

fn check_vec(key: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(scenario_err(&format!("{key}[{i}]"), "a finite number", v[i])),
    }
}

impl Scenario {
    /// Parses TOML text and validates it.
    pub fn from_toml(text: &str) -> Result<Scenario> {
        let s: Scenario = toml::from_str(text).map_err(|e| Error::Scenario(e.message().replace('`', "'").to_string() + &span_hint(text, e.span())))?;
        s.validate()?;
        Ok(s)
    }

    /// Parses JSON text (the plain-data form that crosses process boundaries) and validates it.
    pub fn from_json(text: &str) -> Result<Scenario> {
        let s: Scenario = serde_json::from_str(text).map_err(|e| Error::Scenario(e.to_string().replace('`', "'")))?;
        s.validate()?;
        Ok(s)
    }

    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Scenario(e.to_string()))
    }

    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string(self).map_err(|e| Error::Scenario(e.to_string()))
    }

    /// Checks every value; the error names the key and what was expected.
    pub fn validate(&self) -> Result<()> {
        check_pos("dt", self.dt)?;
        check_pos("duration", self.duration)?;
        // Every tick is recorded (~0.5 kB for 3 segments): keep a run within memory.
        if self.duration / self.dt > 1e6 {
            return Err(scenario_err("duration", "at most 1e6 ticks of dt (split longer runs)", self.duration / self.dt));
        }
        check_pos("goal_tolerance", self.goal_tolerance)?;
        let robot = self.robot.build()?;
        let n3 = robot.n_tendons();
        for (key, q) in [("initial.q", &self.initial.q), ("initial.q_estimate", &self.initial.q_estimate)] {
            if !q.is_empty() {
                if q.len() != n3 {
                    return Err(scenario_err(key, &format!("{n3} tendon deviations (3 per segment)"), q.len()));
                }
                check_vec(key, q)?;
                robot.check_q(key, q).map_err(|e| Error::Scenario(e.to_string()))?;
                for (i, seg) in robot.segments().iter().enumerate() {
                    for j in 0..3 {
                        let v = q[3 * i + j];
                        if v < seg.tendon_min || v > seg.tendon_max {
                            return Err(scenario_err(
                                &format!("{key}[{}]", 3 * i + j),
                                &format!("a value within the tendon limits [{}, {}]", seg.tendon_min, seg.tendon_max),
                                v,
                            ));
                        }
                    }
                }
            }
        }
        let s = &self.sensor;
        check_nonneg("sensor.noise", s.noise)?;
        check_prob("sensor.dropout", s.dropout)?;
        check_prob("sensor.outlier_rate", s.outlier_rate)?;
        check_nonneg("sensor.outlier_scale", s.outlier_scale)?;
        check_nonneg("sensor.obstacle_range", s.obstacle_range)?;
        check_nonneg("sensor.obstacle_noise", s.obstacle_noise)?;
        if s.points_per_obstacle == 0 {
            return Err(scenario_err("sensor.points_per_obstacle", "a positive count", 0));
        }
        let e = &self.estimator;
        check_pos("estimator.process_noise", e.process_noise)?;
        if let Some(r) = e.measurement_noise {
            check_pos("estimator.measurement_noise", r)?;
        } else if s.noise <= 0.0 {
            return Err(scenario_err("estimator.measurement_noise", "a positive variance when sensor.noise is 0", "none"));
        }
        check_pos("estimator.threshold", e.threshold)?;
        check_pos("estimator.initial_covariance", e.initial_covariance)?;
        check_nonneg("estimator.outlier_gate", e.outlier_gate)?;
        if !(e.error_smoothing.is_finite() && (0.0..1.0).contains(&e.error_smoothing)) {
            return Err(scenario_err("estimator.error_smoothing", "a number in [0, 1)", e.error_smoothing));
        }
        let n = &self.navigator;
        check_nonneg("navigator.gain", n.gain)?;
        check_pos("navigator.max_tip_speed", n.max_tip_speed)?;
        check_nonneg("navigator.eta", n.eta)?;
        check_pos("navigator.rho0", n.rho0)?;
        if n.psp_per_segment == 0 {
            return Err(scenario_err("navigator.psp_per_segment", "a positive count", 0));
        }
        check_nonneg("navigator.c", n.c)?;
        check_pos("navigator.rb", n.rb)?;
        check_pos("navigator.max_repulsive_speed", n.max_repulsive_speed)?;
        check_nonneg("navigator.collinear_tol", n.collinear_tol)?;
        check_nonneg("navigator.damping", n.damping)?;
        check_nonneg("navigator.barrier_distance", n.barrier_distance)?;
        check_nonneg("navigator.barrier_margin", n.barrier_margin)?;
        check_nonneg("navigator.barrier_rate", n.barrier_rate)?;
        self.plant.validate()?;
        if self.goals.is_empty() {
            return Err(scenario_err("goals", "at least one [[goals]] entry", 0));
        }
        for (i, g) in self.goals.iter().enumerate() {
            let key = format!("goals[{i}]");
            match (&g.position, &g.circle) {
                (Some(p), None) => check_vec(&format!("{key}.position"), p)?,
                (None, Some(c)) => {
                    check_vec(&format!("{key}.circle.center"), &c.center)?;
                    check_pos(&format!("{key}.circle.radius"), c.radius)?;
                    if !(c.period.is_finite() && c.period != 0.0) {
                        return Err(scenario_err(&format!("{key}.circle.period"), "a non-zero finite number of seconds", c.period));
                    }
                    check_vec(&format!("{key}.circle.normal"), &c.normal)?;
                    let nn = c.normal.iter().map(|v| v * v).sum::<f64>();
                    if nn < 1e-24 {
                        return Err(scenario_err(&format!("{key}.circle.normal"), "a non-zero vector", "zero"));
                    }
                    if !c.phase.is_finite() {
                        return Err(scenario_err(&format!("{key}.circle.phase"), "a finite angle", c.phase));
                    }
                }
                _ => return Err(scenario_err(&key, "exactly one of 'position' and 'circle'", "both or neither")),
            }
            if let Some(d) = g.duration {
                check_pos(&format!("{key}.duration"), d)?;
            }
            if let Some(h) = g.hold {
                check_nonneg(&format!("{key}.hold"), h)?;
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let key = format!("obstacles[{i}]");
            check_vec(&format!("{key}.center"), &o.center)?;
            check_pos(&format!("{key}.radius"), o.radius)?;
            for (k, w) in o.waypoints.iter().enumerate() {
                check_vec(&format!("{key}.waypoints[{k}]"), w)?;
            }
            if !o.waypoints.is_empty() {
                match o.speed {
                    Some(v) => check_pos(&format!("{key}.speed"), v)?,
                    None => return Err(scenario_err(&format!("{key}.speed"), "a speed [m/s] for the waypoints", "none")),
                }
                if o.sinusoid.is_some() {
                    return Err(scenario_err(&key, "either 'waypoints' or 'sinusoid', not both", "both"));
                }
            }
            if let Some(sn) = &o.sinusoid {
                check_vec(&format!("{key}.sinusoid.amplitude"), &sn.amplitude)?;
                check_pos(&format!("{key}.sinusoid.period"), sn.period)?;
            }
            check_nonneg(&format!("{key}.start"), o.start)?;
        }
        Ok(())
    }

    /// Measurement variance used by the estimator.
    pub fn measurement_variance(&self) -> f64 {
        self.estimator.measurement_noise.unwrap_or(self.sensor.noise * self.sensor.noise)
    }
}

fn span_hint(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(r) if r.start <= text.len() => {
            let line = text[..r.start].matches('\n').count() + 1;
            format!(" (line {line})")
        }
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[[goals]]\nposition = [0.05, 0.0, 0.25]\n";

    #[test]
    fn minimal_scenario_parses_with_defaults() {
        let s = Scenario::from_toml(MINIMAL).unwrap();
        assert_eq!(s.robot.segments, 3);
        assert_eq!(s.dt, 0.01);
        let back = Scenario::from_toml(&s.to_toml().unwrap()).unwrap();
        assert_eq!(back, s);
        assert_eq!(Scenario::from_json(&s.to_json().unwrap()).unwrap(), s);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Scenario::from_toml(&format!("dtt = 0.1\n{MINIMAL}")).unwrap_err().to_string();
        assert!(e.contains("dtt"), "{e}");
        let e = Scenario::from_toml(&format!("{MINIMAL}[navigator]\ngian = 1.0\n")).unwrap_err().to_string();
        assert!(e.contains("gian") && e.contains("gain"), "{e}");
    }

    #[test]
    fn bad_value_is_named() {
        let e = Scenario::from_toml(&format!("dt = -0.1\n{MINIMAL}")).unwrap_err().to_string();
        assert!(e.contains("dt: expected a positive"), "{e}");
        let e = Scenario::from_toml("[[goals]]\nposition = [0.0, 0.0, 0.2]\n[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("obstacles[0].radius"), "{e}");
    }
}
