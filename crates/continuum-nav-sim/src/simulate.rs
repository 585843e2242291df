//! The closed loop of Fig. 11.6, whole scenario in one call: plant -> tip sensors -> multistage
//! EKF -> navigator on the estimate (once the estimate is ready and healthy; before that, and
//! whenever the health monitor flags it, the navigator's safe mode on the dead-reckoned state)
//! -> tendon rates -> actuators. `[faults]` corrupt the readings, the detections and the
//! actuators on the way.

use std::time::Instant;

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use continuum_nav_core::navigation::config::Profile;
use continuum_nav_core::navigation::Mode;
use continuum_nav_core::obstacles::Sphere;
use continuum_nav_core::{Method, MultistageEkf, Navigator, Result, Robot, SphereTracker, Supervisor};

use crate::camera::DepthCamera;
use crate::faults::Faults;
use crate::metrics::{clearance_from, Metrics, MetricsAccumulator, TickSample};
use crate::recorder::Recorder;
use crate::scenario::Scenario;
use crate::sensor::{ObstacleSensor, TipSensor};
use crate::shapes::{shapes_clearance, shapes_of};
use crate::world::GoalSequence;

/// Seed offset of the depth camera's noise stream.
const CAMERA_STREAM: u64 = 0xCA3E_7A00_D3F7_0001;

/// What to run: overrides of the scenario's method and seed, and whether to keep the per-tick
/// arrays (sweeps need only the metrics and the clearance series).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunOptions {
    pub method: Option<Method>,
    pub seed: Option<u64>,
    pub record: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions { method: None, seed: None, record: true }
    }
}

/// One run: the scenario that actually ran (method and seed applied), the per-tick arrays (empty
/// unless recorded; `clearance` always) and the metrics.
#[derive(Debug, Clone)]
pub struct SimResult {
    pub scenario: Scenario,
    pub arrays: Recorder,
    pub metrics: Metrics,
}

/// Builds the estimator of a scenario.
pub fn build_estimator(sc: &Scenario, robot: &Robot) -> Result<MultistageEkf> {
    let n3 = robot.n_tendons();
    let settings = sc.estimator.settings(n3, sc.dt, sc.measurement_variance());
    let x0 = if sc.initial.q_estimate.is_empty() { vec![0.0; n3] } else { sc.initial.q_estimate.clone() };
    MultistageEkf::new(robot.clone(), settings, &x0)
}

/// Runs a whole scenario. `method` overrides the scenario's navigator method; `seed` its seed.
pub fn simulate(sc: &Scenario, method: Option<Method>, seed: Option<u64>) -> Result<SimResult> {
    run(sc, RunOptions { method, seed, record: true })
}

/// Runs a whole scenario with `options`.
pub fn run(sc: &Scenario, options: RunOptions) -> Result<SimResult> {
    let mut used = sc.clone();
    if let Some(m) = options.method {
        used.navigator.method = m;
        // "published" describes a chapter method; the guarded navigator always runs as itself.
        if m == Method::Guarded {
            used.navigator.profile = Profile::Project;
        }
    }
    used.seed = options.seed.unwrap_or(sc.seed);
    used.validate()?;
    let sc = &used;
    let robot = sc.robot.build()?;
    let n = robot.n_segments();
    let n3 = robot.n_tendons();
    let mut rng = ChaCha8Rng::seed_from_u64(sc.seed);
    let mut ekf = build_estimator(sc, &robot)?;
    let mut goals = GoalSequence::new(sc.goals.clone())?;
    let (g0, _) = goals.target(0.0);
    let mut nav = Navigator::new(robot.clone(), sc.navigator.clone(), g0, sc.dt)?;
    let tip_sensor = TipSensor::from_spec(&sc.sensor);
    let obs_sensor = ObstacleSensor::from_spec(&robot, &sc.sensor);
    let camera = sc.sensor.camera.as_ref().map(|c| DepthCamera::new(&robot, c)).transpose()?;
    // The camera's own noise stream: the tip readings stay those of the same seed without it.
    let mut camera_rng = ChaCha8Rng::seed_from_u64(sc.seed ^ CAMERA_STREAM);
    let shapes = shapes_of(&sc.boxes, &sc.planes, &sc.capsules);
    let clearance_sigmas = robot.backbone_sigmas(20);
    let mut tracker = SphereTracker::new(sc.tracker.clone())?;
    let mut faults = Faults::new(&sc.faults, n3, sc.dt, sc.seed);
    let mut acc = MetricsAccumulator::new(&robot);
    let ticks = sc.n_ticks();
    let mut rec = Recorder::new(n, sc.obstacles.len(), if options.record { ticks } else { 0 }, options.record);

    let mut q = if sc.initial.q.is_empty() { vec![0.0; n3] } else { sc.initial.q.clone() };
    let mut u_prev = vec![0.0; n3];
    let mut u = vec![0.0; n3];
    let mut y = vec![0.0; n3];
    let mut spheres: Vec<Sphere> = Vec::with_capacity(sc.obstacles.len());
    // Navigation on a trusted estimate, else safe mode on the dead-reckoned state (at first the
    // estimator's initial one).
    let mut supervisor = Supervisor::new(ekf.state(), sc.dt)?;
    for step in 0..ticks {
        let t = step as f64 * sc.dt;
        spheres.clear();
        spheres.extend(sc.obstacles.iter().map(|o| o.sphere_at(t)));
        let frames = robot.frames(&q, false);
        let tips = robot.tips_from(&frames);
        tip_sensor.read(&tips, &mut rng, &mut y);
        faults.tips(t, &mut y);

        let t0 = Instant::now();
        ekf.step(&u_prev, &y)?;
        let t_est = t0.elapsed().as_secs_f64();
        let q_hat = ekf.state().to_vec();

        let (goal, goal_vel) = goals.target(t);
        nav.goal = goal;
        nav.goal_velocity = goal_vel;
        let mut seen = match &camera {
            Some(cam) => cam.sense(&robot, &frames, &spheres, &shapes, sc.sensor.voxel_size, &mut camera_rng)?,
            None => obs_sensor.sense(&robot, &frames, &spheres, &mut rng),
        };
        faults.obstacles(&mut seen);
        tracker.update(&mut seen, sc.dt, None)?;
        let t1 = Instant::now();
        let info = supervisor.command(&ekf, &mut nav, &seen, &mut u)?;
        let t_nav = (info.mode == Mode::Navigate).then(|| t1.elapsed().as_secs_f64());
        let filtered = info.filtered;
        acc.time(t_est, t_nav);
        acc.mode(info.mode);

        let tip_error = (tips[n - 1] - goal).norm();
        let mut clearance = clearance_from(&robot, &frames, &spheres, &clearance_sigmas);
        if !shapes.is_empty() {
            clearance = clearance.min(shapes_clearance(&robot, &frames, &shapes, &clearance_sigmas));
        }
        let est_frames = robot.frames(&q_hat, false);
        let est_tips = robot.tips_from(&est_frames);
        let sample = TickSample {
            t,
            q: &q,
            frames: &frames,
            tips: &tips,
            est_frames: &est_frames,
            est_tips: &est_tips,
            ready: ekf.ready(),
            clearance,
            tip_error,
            filtered,
            mode: info.mode,
            healthy: ekf.healthy(),
        };
        acc.record(&robot, &sample);
        rec.record(&sample, &q_hat, &u, &y, &goal, &spheres, ekf.active_segments());

        goals.advance(t, tip_error, sc.goal_tolerance);
        if sc.stop_at_goal && goals.finished(t) {
            break;
        }
        // Plant (eq. 11.8) through the actuators, clamped to the tendon limits.
        let applied = faults.actuate(t, &u);
        for j in 0..n3 {
            q[j] += sc.dt * applied[j];
        }
        robot.clamp_to_limits(&mut q);
        u_prev.copy_from_slice(&u);
    }

    let position_goals = sc.goals.iter().filter(|g| g.is_position()).count();
    let metrics = acc.finish(sc.navigator.method.name(), sc.seed, sc.dt, n, &ekf, &goals, position_goals);
    Ok(SimResult { scenario: used, arrays: rec, metrics })
}
