//! The metrics of a run (one definition everywhere: docs/design.md "Metrics"), accumulated tick
//! by tick on the true state.

use nalgebra::Vector3;

use continuum_nav_core::kinematics::Frames;
use continuum_nav_core::navigation::Mode;
use continuum_nav_core::obstacles::Sphere;
use continuum_nav_core::{MultistageEkf, Robot};

use crate::body::{Backbone, TrueBody};
use crate::world::GoalSequence;

/// Scalar metrics of one run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Metrics {
    pub method: String,
    pub seed: u64,
    pub ticks: usize,
    pub duration: f64,
    pub collided: bool,
    /// Reached every position goal and, at the end, still within the goal tolerance
    /// (runs stop `hold` seconds after reaching).
    pub held: bool,
    /// Reached, held and never collided: the one success of every table and summary.
    pub success: bool,
    /// Smallest clearance over the run \[m\] (+inf without obstacles).
    pub min_clearance: f64,
    pub reached: bool,
    pub goals_reached: usize,
    pub position_goals: usize,
    pub time_to_goal: Option<f64>,
    pub final_tip_error: f64,
    pub path_length: f64,
    pub ready_time: Option<f64>,
    pub stage_times: Vec<f64>,
    pub tip_rmse: Option<f64>,
    pub backbone_rmse: Option<f64>,
    pub max_length_change: f64,
    pub mean_length_change: f64,
    pub us_per_tick: f64,
    pub estimator_us_per_tick: f64,
    pub navigator_us_per_tick: f64,
    pub rejected_readings: usize,
    pub filtered_ticks: usize,
    /// Ticks on which the safety filter's rows could not all hold (the least-violating command
    /// was sent: an assumption of docs/safety.md, the speed bound or the retreat capacity, failed).
    pub infeasible_ticks: usize,
    /// Largest margin the safety filter's rows kept \[m\] (`barrier_margin`, or the estimate's
    /// 3-sigma backbone error when larger: docs/safety.md item 4).
    pub margin_max: f64,
    /// Ticks in safe mode (estimate not trusted): holding, and retreating.
    pub hold_ticks: usize,
    pub retreat_ticks: usize,
    /// Ticks on which each health flag was raised (docs/safety.md "Health monitor").
    pub health_rejecting: usize,
    pub health_inconsistent: usize,
    pub health_stuck_sensor: usize,
    pub health_biased_sensor: usize,
    pub health_actuator: usize,
    pub health_lockout: usize,
    /// Covariance re-initialisations of the estimator after a lockout.
    pub reinits: usize,
    /// The plant that was driven ("constant-curvature", "cosserat", ...).
    pub plant: String,
    /// Physical plants (a sampled body): RMS and largest distance \[m\] of the real segment
    /// ends from the constant-curvature tips of the tendon state measured on the plant (the
    /// model mismatch the estimator faces); None on the constant-curvature plant.
    pub shape_error_rms: Option<f64>,
    pub shape_error_max: Option<f64>,
    /// Physical plants: per tick after convergence, the largest distance \[m\] of the estimated
    /// backbone from the real one (99th percentile and largest over the run): what the safety
    /// margin must cover; None on the constant-curvature plant.
    pub body_error_p99: Option<f64>,
    pub body_error_max: Option<f64>,
    /// The plant's own figures (e.g. the rod's cost per tick), by name.
    #[serde(flatten)]
    pub plant_metrics: std::collections::BTreeMap<String, f64>,
}

/// Clearance of the body (true state) to `spheres` \[m\]: dense samples refined on the continuous
/// backbone; +inf without spheres.
pub fn body_clearance(robot: &Robot, q: &[f64], spheres: &[Sphere], sigmas: &[f64]) -> f64 {
    if spheres.is_empty() {
        return f64::INFINITY;
    }
    TrueBody::Arcs(robot.frames(q, false)).sphere_clearance(robot, spheres, sigmas)
}

/// What the controller knew in one tick (absent when the controller runs elsewhere, e.g. in a
/// ROS 2 navigator node).
pub struct EstimateSample<'a> {
    /// Estimated tendon deviations (3N) \[m\].
    pub q: &'a [f64],
    pub frames: &'a Frames,
    pub tips: &'a [Vector3<f64>],
    pub ready: bool,
    pub active_segments: usize,
    pub filtered: bool,
    /// The safety filter's rows could not all hold this tick.
    pub infeasible: bool,
    /// The margin its rows kept \[m\].
    pub margin: f64,
    /// What the navigator did this tick.
    pub mode: Mode,
    /// No health flag raised this tick.
    pub healthy: bool,
}

/// What one tick contributes to the metrics.
pub struct TickSample<'a> {
    pub t: f64,
    /// True tendon deviations (3N) \[m\] (as measured on a physical plant).
    pub q: &'a [f64],
    pub body: &'a TrueBody,
    pub tips: &'a [Vector3<f64>],
    pub clearance: f64,
    pub tip_error: f64,
    pub estimate: Option<EstimateSample<'a>>,
}

/// Running sums of the metrics.
#[derive(Debug, Clone)]
pub struct MetricsAccumulator {
    rmse_sigmas: Vec<f64>,
    ticks: usize,
    last_t: f64,
    min_clearance: f64,
    final_tip_error: f64,
    tip_se: f64,
    tip_cnt: usize,
    bb_se: f64,
    bb_cnt: usize,
    len_max: f64,
    len_sum: f64,
    path: f64,
    last_tip: Option<Vector3<f64>>,
    filtered: usize,
    infeasible: usize,
    margin_max: f64,
    first_ready: Option<f64>,
    t_est: f64,
    t_nav: f64,
    nav_ticks: usize,
    hold: usize,
    retreat: usize,
    shape_se: f64,
    shape_max: f64,
    body_errors: Vec<f64>,
}

impl MetricsAccumulator {
    pub fn new(robot: &Robot) -> Self {
        MetricsAccumulator {
            rmse_sigmas: robot.backbone_sigmas(10),
            ticks: 0,
            last_t: 0.0,
            min_clearance: f64::INFINITY,
            final_tip_error: f64::NAN,
            tip_se: 0.0,
            tip_cnt: 0,
            bb_se: 0.0,
            bb_cnt: 0,
            len_max: 0.0,
            len_sum: 0.0,
            path: 0.0,
            last_tip: None,
            filtered: 0,
            infeasible: 0,
            margin_max: 0.0,
            first_ready: None,
            t_est: 0.0,
            t_nav: 0.0,
            nav_ticks: 0,
            hold: 0,
            retreat: 0,
            shape_se: 0.0,
            shape_max: 0.0,
            body_errors: Vec::new(),
        }
    }

    /// Counts the navigator's mode of one tick.
    fn mode(&mut self, mode: Mode) {
        match mode {
            Mode::Navigate => {}
            Mode::Hold => self.hold += 1,
            Mode::Retreat => self.retreat += 1,
        }
    }

    /// Adds the compute time of one tick \[s\]; `navigator` is None when it did not run.
    pub fn time(&mut self, estimator: f64, navigator: Option<f64>) {
        self.t_est += estimator;
        if let Some(t) = navigator {
            self.t_nav += t;
            self.nav_ticks += 1;
        }
    }

    pub fn record(&mut self, robot: &Robot, s: &TickSample<'_>) {
        let n = robot.n_segments();
        self.ticks += 1;
        self.last_t = s.t;
        self.min_clearance = self.min_clearance.min(s.clearance);
        self.final_tip_error = s.tip_error;
        let sampled = matches!(s.body, TrueBody::Sampled(_));
        if let Some(e) = &s.estimate {
            self.filtered += usize::from(e.filtered);
            self.infeasible += usize::from(e.infeasible);
            self.margin_max = self.margin_max.max(e.margin);
            self.mode(e.mode);
            if e.ready {
                self.first_ready.get_or_insert(s.t);
                for i in 0..n {
                    self.tip_se += (e.tips[i] - s.tips[i]).norm_squared();
                    self.tip_cnt += 1;
                }
                let mut worst: f64 = 0.0;
                for &sg in &self.rmse_sigmas {
                    let d2 = (robot.position_at(e.frames, sg) - s.body.point(robot, sg)).norm_squared();
                    self.bb_se += d2;
                    self.bb_cnt += 1;
                    worst = worst.max(d2);
                }
                if sampled {
                    self.body_errors.push(worst.sqrt());
                }
            }
        }
        if sampled {
            if let Ok(model) = robot.tips(s.q) {
                for (m, p) in model.iter().zip(s.tips) {
                    let d = (m - p).norm();
                    self.shape_se += d * d;
                    self.shape_max = self.shape_max.max(d);
                }
            }
        }
        for (i, a) in robot.arc_lengths(s.q).iter().enumerate() {
            let d = (a - robot.segments()[i].length).abs();
            self.len_max = self.len_max.max(d);
            self.len_sum += d;
        }
        let tip = s.tips[n - 1];
        if let Some(l) = self.last_tip {
            self.path += (tip - l).norm();
        }
        self.last_tip = Some(tip);
    }

    /// The metrics of the finished run.
    pub fn finish(&self, run: &RunSummary<'_>) -> Metrics {
        let goals = run.goals;
        let goals_reached = goals.reached.iter().filter(|x| x.is_some()).count();
        let reached = run.position_goals > 0 && goals_reached == run.position_goals;
        let ticks = self.ticks;
        let held = reached && self.final_tip_error < run.tolerance;
        let collided = self.min_clearance < 0.0;
        let h = run.ekf.map(|e| e.health().counts()).unwrap_or_default();
        let sampled = self.shape_max > 0.0 || !self.body_errors.is_empty();
        let mut errs = self.body_errors.clone();
        errs.sort_by(f64::total_cmp);
        let n_shape = ticks * run.n_segments;
        Metrics {
            method: run.method.to_string(),
            seed: run.seed,
            ticks,
            duration: if ticks > 0 { self.last_t } else { 0.0 },
            collided,
            held,
            success: held && !collided,
            min_clearance: self.min_clearance,
            reached,
            goals_reached,
            position_goals: run.position_goals,
            time_to_goal: if reached { goals.reached.iter().rev().find_map(|x| *x) } else { None },
            final_tip_error: self.final_tip_error,
            path_length: self.path,
            ready_time: run.ekf.and_then(|e| e.ready_step()).map(|s| s.saturating_sub(1) as f64 * run.dt).or(self.first_ready),
            stage_times: run.ekf.map(|e| e.join_steps().iter().map(|&s| s.saturating_sub(1) as f64 * run.dt).collect()).unwrap_or_default(),
            tip_rmse: (self.tip_cnt > 0).then(|| (self.tip_se / self.tip_cnt as f64).sqrt()),
            backbone_rmse: (self.bb_cnt > 0).then(|| (self.bb_se / self.bb_cnt as f64).sqrt()),
            max_length_change: self.len_max,
            mean_length_change: self.len_sum / (ticks * run.n_segments) as f64,
            us_per_tick: 1e6 * (self.t_est / ticks as f64 + self.t_nav / self.nav_ticks.max(1) as f64),
            estimator_us_per_tick: 1e6 * self.t_est / ticks as f64,
            navigator_us_per_tick: 1e6 * self.t_nav / self.nav_ticks.max(1) as f64,
            rejected_readings: run.ekf.map_or(0, |e| e.rejected()),
            filtered_ticks: self.filtered,
            infeasible_ticks: self.infeasible,
            margin_max: self.margin_max,
            hold_ticks: self.hold,
            retreat_ticks: self.retreat,
            health_rejecting: h[0],
            health_inconsistent: h[1],
            health_stuck_sensor: h[2],
            health_biased_sensor: h[3],
            health_actuator: h[4],
            health_lockout: h[5],
            reinits: run.ekf.map_or(0, |e| e.health().reinits()),
            plant: run.plant.to_string(),
            shape_error_rms: (sampled && n_shape > 0).then(|| (self.shape_se / n_shape as f64).sqrt()),
            shape_error_max: sampled.then_some(self.shape_max),
            body_error_p99: percentile(&errs, 0.99),
            body_error_max: errs.last().copied(),
            plant_metrics: run.plant_metrics.clone(),
        }
    }
}

/// What [`MetricsAccumulator::finish`] needs besides the sums.
pub struct RunSummary<'a> {
    pub method: &'a str,
    pub seed: u64,
    pub dt: f64,
    pub n_segments: usize,
    /// The estimator of the run (None when the controller ran elsewhere).
    pub ekf: Option<&'a MultistageEkf>,
    pub goals: &'a GoalSequence,
    pub position_goals: usize,
    /// Goal tolerance \[m\] (the held test).
    pub tolerance: f64,
    pub plant: &'a str,
    pub plant_metrics: std::collections::BTreeMap<String, f64>,
}

/// The `p` quantile of the sorted `v`, linear between ranks (numpy's default); None when empty.
fn percentile(v: &[f64], p: f64) -> Option<f64> {
    let last = v.len().checked_sub(1)?;
    let pos = last as f64 * p;
    let (lo, hi) = (pos.floor() as usize, pos.ceil() as usize);
    Some(v[lo] + (v[hi] - v[lo]) * (pos - lo as f64))
}
