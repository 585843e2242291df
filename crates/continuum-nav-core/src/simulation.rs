//! The closed loop of Fig. 11.6, whole scenario in one call: plant -> tip sensors -> multistage
//! EKF -> navigator on the estimate (active once the estimate is ready) -> tendon rates.

use std::time::Instant;

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use crate::error::Result;
use crate::estimation::{EkfSettings, MultistageEkf};
use crate::kinematics::Robot;
use crate::navigation::Navigator;
use crate::obstacles::{closest_contact, Obstacles, Sphere};
use crate::scenario::{GoalSpec, Method, ObstacleSpec, PathMode, Scenario};
use crate::sensor::{ObstacleSensor, SphereTracker, TipSensor};

/// Position of a moving sphere's centre at time t.
pub fn obstacle_center(o: &ObstacleSpec, t: f64) -> Vector3<f64> {
    let c = Vector3::from(o.center);
    let tau = (t - o.start).max(0.0);
    if let Some(s) = &o.sinusoid {
        let w = (2.0 * std::f64::consts::PI * tau / s.period + s.phase).sin() - s.phase.sin();
        return c + Vector3::from(s.amplitude) * w;
    }
    if o.waypoints.is_empty() {
        return c;
    }
    let mut pts: Vec<Vector3<f64>> = std::iter::once(c).chain(o.waypoints.iter().map(|w| Vector3::from(*w))).collect();
    if o.path == PathMode::Loop {
        pts.push(c);
    }
    let seglens: Vec<f64> = pts.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = seglens.iter().sum();
    if total <= 0.0 {
        return c;
    }
    let mut d = o.speed.unwrap_or(0.0) * tau;
    match o.path {
        PathMode::Once => d = d.min(total),
        PathMode::Loop => d %= total,
        PathMode::Pingpong => {
            d %= 2.0 * total;
            if d > total {
                d = 2.0 * total - d;
            }
        }
    }
    for (k, l) in seglens.iter().enumerate() {
        if d <= *l || k == seglens.len() - 1 {
            let f = if *l > 0.0 { (d / l).min(1.0) } else { 0.0 };
            return pts[k] + (pts[k + 1] - pts[k]) * f;
        }
        d -= l;
    }
    *pts.last().unwrap_or(&c)
}

/// The goal sequence: which goal is active, and where it is.
#[derive(Debug, Clone)]
pub struct GoalSequence {
    goals: Vec<GoalSpec>,
    index: usize,
    started: f64,
    reached_at: Option<f64>,
    /// For every goal: the time it was first reached (position goals only).
    pub reached: Vec<Option<f64>>,
}

impl GoalSequence {
    /// A sequence of at least one goal, each with exactly one of `position` and `circle`.
    pub fn new(goals: Vec<GoalSpec>) -> Result<Self> {
        if goals.is_empty() {
            return Err(crate::error::invalid("goals", "at least one goal", 0));
        }
        if let Some(i) = goals.iter().position(|g| g.position.is_some() == g.circle.is_some()) {
            return Err(crate::error::invalid(&format!("goals[{i}]"), "exactly one of 'position' and 'circle'", "both or neither"));
        }
        let n = goals.len();
        Ok(GoalSequence { goals, index: 0, started: 0.0, reached_at: None, reached: vec![None; n] })
    }

    pub fn index(&self) -> usize {
        self.index
    }

    /// Position and velocity of the active goal at time t.
    pub fn target(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let g = &self.goals[self.index];
        let c = match (&g.position, &g.circle) {
            (Some(p), _) => return (Vector3::from(*p), Vector3::zeros()),
            (None, Some(c)) => c,
            // Unreachable: `new` checked that every goal has exactly one of the two.
            (None, None) => return (Vector3::zeros(), Vector3::zeros()),
        };
        let n = Vector3::from(c.normal).normalize();
        let e1 = crate::fields::perpendicular(&n, &Vector3::x());
        let e2 = n.cross(&e1);
        let w = 2.0 * std::f64::consts::PI / c.period;
        let a = w * (t - self.started) + c.phase;
        let p = Vector3::from(c.center) + (e1 * a.cos() + e2 * a.sin()) * c.radius;
        let v = (-e1 * a.sin() + e2 * a.cos()) * (c.radius * w);
        (p, v)
    }

    /// Records the tip error of this tick and moves on to the next goal when due.
    pub fn advance(&mut self, t: f64, tip_error: f64, tolerance: f64) {
        let g = &self.goals[self.index];
        if g.position.is_some() && tip_error < tolerance && self.reached_at.is_none() {
            self.reached_at = Some(t);
            self.reached[self.index].get_or_insert(t);
        }
        if self.index + 1 >= self.goals.len() {
            return;
        }
        let by_time = g.duration.is_some_and(|d| t - self.started >= d);
        let by_reach = match (g.hold, self.reached_at) {
            (Some(h), Some(r)) => t - r >= h,
            _ => false,
        };
        if by_time || by_reach {
            self.index += 1;
            self.started = t;
            self.reached_at = None;
        }
    }

    /// Whether the run may stop: on the last goal, reached, and held.
    pub fn finished(&self, t: f64) -> bool {
        let g = &self.goals[self.index];
        self.index + 1 == self.goals.len()
            && match self.reached_at {
                Some(r) => t - r >= g.hold.unwrap_or(0.0),
                None => false,
            }
    }
}

/// Per-tick arrays (row-major) and scalar metrics of one run.
#[derive(Debug, Clone, Default)]
pub struct SimResult {
    pub n_segments: usize,
    pub n_spheres: usize,
    pub t: Vec<f64>,
    pub q_true: Vec<f64>,
    pub q_est: Vec<f64>,
    pub commands: Vec<f64>,
    pub measurements: Vec<f64>,
    pub tips_true: Vec<f64>,
    pub tips_est: Vec<f64>,
    pub goals: Vec<f64>,
    pub spheres: Vec<f64>,
    pub clearance: Vec<f64>,
    pub tip_error: Vec<f64>,
    pub ready: Vec<bool>,
    pub active_segments: Vec<u32>,
    pub metrics: Metrics,
}

/// Scalar metrics (DESIGN.md "Metrics").
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Metrics {
    pub method: String,
    pub seed: u64,
    pub ticks: usize,
    pub duration: f64,
    pub collided: bool,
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
}

/// Clearance of the body (true state) to `spheres`: dense samples refined on the continuous
/// backbone; +inf without spheres.
pub fn body_clearance(robot: &Robot, q: &[f64], spheres: &[Sphere], sigmas: &[f64]) -> f64 {
    if spheres.is_empty() {
        return f64::INFINITY;
    }
    let frames = robot.frames(q, false);
    let obs = Obstacles { spheres: spheres.to_vec(), points: Vec::new() };
    (0..spheres.len())
        .map(|g| closest_contact(robot, &frames, &obs, g, sigmas, true).clearance)
        .fold(f64::INFINITY, f64::min)
}

/// Builds the estimator of a scenario.
pub fn build_estimator(sc: &Scenario, robot: &Robot) -> Result<MultistageEkf> {
    let n3 = robot.n_tendons();
    let e = &sc.estimator;
    let mut settings = EkfSettings::new(n3, sc.dt, e.process_noise, sc.measurement_variance(), e.threshold);
    settings.initial_covariance = e.initial_covariance;
    settings.init_state = e.init_state;
    settings.outlier_gate = e.outlier_gate;
    settings.error_smoothing = e.error_smoothing;
    settings.all_segments = e.all_segments;
    let x0 = if sc.initial.q_estimate.is_empty() { vec![0.0; n3] } else { sc.initial.q_estimate.clone() };
    MultistageEkf::new(robot.clone(), settings, &x0)
}

/// Runs a whole scenario. `method` overrides the scenario's navigator method; `seed` its seed.
pub fn simulate(sc: &Scenario, method: Option<Method>, seed: Option<u64>) -> Result<SimResult> {
    sc.validate()?;
    let robot = sc.robot.build()?;
    let n = robot.n_segments();
    let n3 = robot.n_tendons();
    let mut spec = sc.navigator.clone();
    if let Some(m) = method {
        spec.method = m;
    }
    let seed = seed.unwrap_or(sc.seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut ekf = build_estimator(sc, &robot)?;
    let mut goals = GoalSequence::new(sc.goals.clone())?;
    let (g0, _) = goals.target(0.0);
    let mut nav = Navigator::new(robot.clone(), spec.clone(), g0, sc.dt)?;
    let tip_sensor = TipSensor::from_spec(&sc.sensor);
    let obs_sensor = ObstacleSensor::from_spec(&robot, &sc.sensor);
    let clearance_sigmas = robot.backbone_sigmas(20);
    let rmse_sigmas = robot.backbone_sigmas(10);

    let ticks = (sc.duration / sc.dt).round() as usize + 1;
    let k = sc.obstacles.len();
    let mut r = SimResult { n_segments: n, n_spheres: k, ..Default::default() };
    let mut q = if sc.initial.q.is_empty() { vec![0.0; n3] } else { sc.initial.q.clone() };
    let mut u_prev = vec![0.0; n3];
    let mut u = vec![0.0; n3];
    let mut y = vec![0.0; n3];
    let (mut t_est, mut t_nav) = (0.0f64, 0.0f64);
    let (mut tip_se, mut tip_cnt, mut bb_se, mut bb_cnt) = (0.0, 0usize, 0.0, 0usize);
    let (mut len_max, mut len_sum) = (0.0f64, 0.0f64);
    let mut path = 0.0;
    let mut last_tip: Option<Vector3<f64>> = None;
    let mut filtered = 0usize;
    let mut nav_ticks = 0usize;
    let mut ready_time = None;
    let mut tracker = SphereTracker::default();

    for step in 0..ticks {
        let t = step as f64 * sc.dt;
        let spheres: Vec<Sphere> = sc.obstacles.iter().map(|o| Sphere::new(obstacle_center(o, t), o.radius)).collect();
        let frames = robot.frames(&q, false);
        let tips = robot.tips_from(&frames);
        tip_sensor.read(&tips, &mut rng, &mut y);

        let t0 = Instant::now();
        ekf.step(&u_prev, &y)?;
        t_est += t0.elapsed().as_secs_f64();
        let q_hat = ekf.state().to_vec();

        let (goal, goal_vel) = goals.target(t);
        nav.goal = goal;
        nav.goal_velocity = goal_vel;
        let body: Vec<(Vector3<f64>, f64)> =
            obs_sensor.sigmas().iter().map(|&s| (robot.pose_at(&frames, s).p, robot.radius_at(s))).collect();
        let mut seen = obs_sensor.sense(&body, &spheres, &mut rng);
        tracker.update(&mut seen, sc.dt);
        if ekf.ready() {
            ready_time.get_or_insert(t);
            let t1 = Instant::now();
            let info = nav.command(&q_hat, &seen, &mut u)?;
            t_nav += t1.elapsed().as_secs_f64();
            filtered += usize::from(info.filtered);
            nav_ticks += 1;
        } else {
            u.iter_mut().for_each(|v| *v = 0.0);
        }

        // Record the tick.
        let tip = tips[n - 1];
        let tip_error = (tip - goal).norm();
        let clearance = body_clearance(&robot, &q, &spheres, &clearance_sigmas);
        let est_frames = robot.frames(&q_hat, false);
        let est_tips = robot.tips_from(&est_frames);
        r.t.push(t);
        r.q_true.extend_from_slice(&q);
        r.q_est.extend_from_slice(&q_hat);
        r.commands.extend_from_slice(&u);
        r.measurements.extend_from_slice(&y);
        for i in 0..n {
            r.tips_true.extend_from_slice(tips[i].as_slice());
            r.tips_est.extend_from_slice(est_tips[i].as_slice());
        }
        r.goals.extend_from_slice(goal.as_slice());
        for s in &spheres {
            r.spheres.extend_from_slice(&[s.center.x, s.center.y, s.center.z, s.radius]);
        }
        r.clearance.push(clearance);
        r.tip_error.push(tip_error);
        r.ready.push(ekf.ready());
        r.active_segments.push(ekf.active_segments() as u32);
        if ekf.ready() {
            for i in 0..n {
                tip_se += (est_tips[i] - tips[i]).norm_squared();
                tip_cnt += 1;
            }
            for &s in &rmse_sigmas {
                bb_se += (robot.pose_at(&est_frames, s).p - robot.pose_at(&frames, s).p).norm_squared();
                bb_cnt += 1;
            }
        }
        for (i, s) in robot.arc_lengths(&q).iter().enumerate() {
            let d = (s - robot.segments()[i].length).abs();
            len_max = len_max.max(d);
            len_sum += d;
        }
        if let Some(l) = last_tip {
            path += (tip - l).norm();
        }
        last_tip = Some(tip);

        goals.advance(t, tip_error, sc.goal_tolerance);
        if sc.stop_at_goal && goals.finished(t) {
            break;
        }
        // Plant (eq. 11.8), clamped to the tendon limits.
        for j in 0..n3 {
            q[j] += sc.dt * u[j];
        }
        robot.clamp_to_limits(&mut q);
        u_prev.copy_from_slice(&u);
    }

    let ticks_run = r.t.len();
    let min_clearance = r.clearance.iter().copied().fold(f64::INFINITY, f64::min);
    let position_goals = sc.goals.iter().filter(|g| g.position.is_some()).count();
    let goals_reached = goals.reached.iter().filter(|x| x.is_some()).count();
    let reached = position_goals > 0 && goals_reached == position_goals;
    let time_to_goal = if reached { goals.reached.iter().rev().find_map(|x| *x) } else { None };
    let stage_times = ekf.join_steps().iter().map(|&s| s.saturating_sub(1) as f64 * sc.dt).collect();
    let dt = sc.dt;
    r.metrics = Metrics {
        method: spec.method.name().to_string(),
        seed,
        ticks: ticks_run,
        duration: r.t.last().copied().unwrap_or(0.0),
        collided: min_clearance < 0.0,
        min_clearance,
        reached,
        goals_reached,
        position_goals,
        time_to_goal,
        final_tip_error: r.tip_error.last().copied().unwrap_or(f64::NAN),
        path_length: path,
        ready_time: ekf.ready_step().map(|s| s.saturating_sub(1) as f64 * dt).or(ready_time),
        stage_times,
        tip_rmse: (tip_cnt > 0).then(|| (tip_se / tip_cnt as f64).sqrt()),
        backbone_rmse: (bb_cnt > 0).then(|| (bb_se / bb_cnt as f64).sqrt()),
        max_length_change: len_max,
        mean_length_change: len_sum / (ticks_run * n) as f64,
        us_per_tick: 1e6 * (t_est / ticks_run as f64 + t_nav / nav_ticks.max(1) as f64),
        estimator_us_per_tick: 1e6 * t_est / ticks_run as f64,
        navigator_us_per_tick: 1e6 * t_nav / nav_ticks.max(1) as f64,
        rejected_readings: ekf.rejected(),
        filtered_ticks: filtered,
    };
    Ok(r)
}
