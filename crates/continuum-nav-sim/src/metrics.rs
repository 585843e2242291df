//! The metrics of a run (one definition everywhere: docs/design.md "Metrics"), accumulated tick
//! by tick on the true state.

use nalgebra::Vector3;

use continuum_nav_core::kinematics::Frames;
use continuum_nav_core::navigation::Mode;
use continuum_nav_core::obstacles::{closest_contacts, Obstacles, Sphere};
use continuum_nav_core::{MultistageEkf, Robot};

use crate::world::GoalSequence;

/// Scalar metrics of one run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Metrics {
    pub method: String,
    pub seed: u64,
    pub ticks: usize,
    pub duration: f64,
    pub collided: bool,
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
}

/// Clearance of the body (true state) to `spheres` \[m\]: dense samples refined on the continuous
/// backbone; +inf without spheres.
pub fn body_clearance(robot: &Robot, q: &[f64], spheres: &[Sphere], sigmas: &[f64]) -> f64 {
    if spheres.is_empty() {
        return f64::INFINITY;
    }
    let frames = robot.frames(q, false);
    clearance_from(robot, &frames, spheres, sigmas)
}

/// [`body_clearance`] on the frames of the true state, computed once per tick by the caller.
pub fn clearance_from(robot: &Robot, frames: &Frames, spheres: &[Sphere], sigmas: &[f64]) -> f64 {
    if spheres.is_empty() {
        return f64::INFINITY;
    }
    let obs = Obstacles::from_spheres(spheres.to_vec());
    closest_contacts(robot, frames, &obs, sigmas, true).iter().map(|c| c.clearance).fold(f64::INFINITY, f64::min)
}

/// What one tick contributes to the metrics.
pub struct TickSample<'a> {
    pub t: f64,
    pub q: &'a [f64],
    pub frames: &'a Frames,
    pub tips: &'a [Vector3<f64>],
    pub est_frames: &'a Frames,
    pub est_tips: &'a [Vector3<f64>],
    pub ready: bool,
    pub clearance: f64,
    pub tip_error: f64,
    pub filtered: bool,
    /// What the navigator did this tick.
    pub mode: Mode,
    /// No health flag raised this tick.
    pub healthy: bool,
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
    first_ready: Option<f64>,
    t_est: f64,
    t_nav: f64,
    nav_ticks: usize,
    hold: usize,
    retreat: usize,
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
            first_ready: None,
            t_est: 0.0,
            t_nav: 0.0,
            nav_ticks: 0,
            hold: 0,
            retreat: 0,
        }
    }

    /// Counts the navigator's mode of one tick.
    pub fn mode(&mut self, mode: Mode) {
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
        self.filtered += usize::from(s.filtered);
        if s.ready {
            self.first_ready.get_or_insert(s.t);
            for i in 0..n {
                self.tip_se += (s.est_tips[i] - s.tips[i]).norm_squared();
                self.tip_cnt += 1;
            }
            for &sg in &self.rmse_sigmas {
                self.bb_se += (robot.position_at(s.est_frames, sg) - robot.position_at(s.frames, sg)).norm_squared();
                self.bb_cnt += 1;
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
    #[allow(clippy::too_many_arguments)]
    pub fn finish(&self, method: &str, seed: u64, dt: f64, n_segments: usize, ekf: &MultistageEkf, goals: &GoalSequence, position_goals: usize) -> Metrics {
        let goals_reached = goals.reached.iter().filter(|x| x.is_some()).count();
        let reached = position_goals > 0 && goals_reached == position_goals;
        let ticks = self.ticks;
        let h = ekf.health().counts();
        Metrics {
            method: method.to_string(),
            seed,
            ticks,
            duration: if ticks > 0 { self.last_t } else { 0.0 },
            collided: self.min_clearance < 0.0,
            min_clearance: self.min_clearance,
            reached,
            goals_reached,
            position_goals,
            time_to_goal: if reached { goals.reached.iter().rev().find_map(|x| *x) } else { None },
            final_tip_error: self.final_tip_error,
            path_length: self.path,
            ready_time: ekf.ready_step().map(|s| s.saturating_sub(1) as f64 * dt).or(self.first_ready),
            stage_times: ekf.join_steps().iter().map(|&s| s.saturating_sub(1) as f64 * dt).collect(),
            tip_rmse: (self.tip_cnt > 0).then(|| (self.tip_se / self.tip_cnt as f64).sqrt()),
            backbone_rmse: (self.bb_cnt > 0).then(|| (self.bb_se / self.bb_cnt as f64).sqrt()),
            max_length_change: self.len_max,
            mean_length_change: self.len_sum / (ticks * n_segments) as f64,
            us_per_tick: 1e6 * (self.t_est / ticks as f64 + self.t_nav / self.nav_ticks.max(1) as f64),
            estimator_us_per_tick: 1e6 * self.t_est / ticks as f64,
            navigator_us_per_tick: 1e6 * self.t_nav / self.nav_ticks.max(1) as f64,
            rejected_readings: ekf.rejected(),
            filtered_ticks: self.filtered,
            hold_ticks: self.hold,
            retreat_ticks: self.retreat,
            health_rejecting: h[0],
            health_inconsistent: h[1],
            health_stuck_sensor: h[2],
            health_biased_sensor: h[3],
            health_actuator: h[4],
            health_lockout: h[5],
            reinits: ekf.health().reinits(),
        }
    }
}
