//! The world half of the closed loop: the plant, its sensors and the scenario's world around it
//! (moving spheres, shapes, goals, faults), with the metrics and the recorded arrays judged on
//! the true body. Per tick: [`SimWorld::observe`] (what the robot's sensors report), then
//! [`SimWorld::apply`] (the command goes to the actuators and the plant moves).
//!
//! The simulated session drives it with its own controller; the ROS 2 sim node drives it with
//! commands that arrive over DDS.

use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

use continuum_nav_core::obstacles::{Obstacles, Sphere};
use continuum_nav_core::{Error, MultistageEkf, Result, Robot};

use crate::body::TrueBody;
use crate::camera::DepthCamera;
use crate::camera_map::CameraMap;
use crate::faults::Faults;
use crate::metrics::{EstimateSample, Metrics, MetricsAccumulator, RunSummary, TickSample};
use crate::plant::Plant;
use crate::recorder::Recorder;
use crate::scenario::Scenario;
use crate::sensor::{ObstacleSensor, SensorSpec, TipSensor};
use crate::shapes::{shapes_of, Shape};
use crate::world::GoalSequence;

/// Seed offset of the depth camera's noise stream.
const CAMERA_STREAM: u64 = 0xCA3E_7A00_D3F7_0001;

/// What the robot's sensors report in one tick (the tip readings: [`SimWorld::readings`]).
#[derive(Debug, Clone)]
pub struct Observation {
    /// Time \[s\].
    pub t: f64,
    /// The sensed obstacles (spheres and/or a point cloud; no memory, no velocities yet).
    pub seen: Obstacles,
    /// The active goal \[m\] and its velocity \[m/s\].
    pub goal: Vector3<f64>,
    pub goal_velocity: Vector3<f64>,
}

/// The plant, the sensors and the scenario's world of one run.
pub struct SimWorld {
    sc: Scenario,
    robot: Robot,
    plant: Box<dyn Plant>,
    rng: ChaCha8Rng,
    camera_rng: ChaCha8Rng,
    tip_sensor: TipSensor,
    obs_sensor: ObstacleSensor,
    camera: Option<DepthCamera>,
    // Camera map (cameramap branch): every camera's frame fused into one voxel map, whose cloud
    // the navigator gets (None: the single camera's points, as before).
    map: Option<CameraMap>,
    shapes: Vec<Shape>,
    clearance_sigmas: Vec<f64>,
    faults: Faults,
    goals: GoalSequence,
    acc: MetricsAccumulator,
    rec: Recorder,
    step: usize,
    ticks: usize,
    finished: bool,
    // This tick, between observe and apply.
    spheres: Vec<Sphere>,
    body: Option<TrueBody>,
    tips: Vec<Vector3<f64>>,
    y: Vec<f64>,
    goal: Vector3<f64>,
    clearance: f64,
    tip_error: f64,
    // A user's changes (the live view): a sphere put somewhere, a goal set by hand.
    placed: Vec<Option<Vector3<f64>>>,
    goal_override: Option<Vector3<f64>>,
}

impl SimWorld {
    /// The world of a validated scenario `sc` around `plant`, recording every array when
    /// `record` (else the metrics and the clearance series).
    pub fn new(sc: &Scenario, plant: Box<dyn Plant>, record: bool) -> Result<Self> {
        let robot = sc.robot.build()?;
        let n3 = robot.n_tendons();
        if plant.q().len() != n3 {
            return Err(Error::InvalidArgument { name: "plant".into(), expected: format!("a plant of {n3} tendons"), got: plant.q().len().to_string() });
        }
        let map = CameraMap::of(&robot, &sc.sensor)?;
        let camera = if map.is_some() { None } else { sc.sensor.camera.as_ref().map(|c| DepthCamera::new(&robot, c)).transpose()? };
        let ticks = sc.n_ticks();
        let goals = GoalSequence::new(sc.goals.clone())?;
        let (goal, _) = goals.target(0.0);
        Ok(SimWorld {
            rng: ChaCha8Rng::seed_from_u64(sc.seed),
            // The camera's own noise stream: the tip readings stay those of the same seed without it.
            camera_rng: ChaCha8Rng::seed_from_u64(sc.seed ^ CAMERA_STREAM),
            tip_sensor: TipSensor::from_spec(&sc.sensor),
            obs_sensor: ObstacleSensor::from_spec(&robot, &sc.sensor),
            camera,
            map,
            shapes: shapes_of(&sc.boxes, &sc.planes, &sc.capsules),
            clearance_sigmas: robot.backbone_sigmas(20),
            faults: Faults::new(&sc.faults, n3, sc.dt, sc.seed),
            goals,
            acc: MetricsAccumulator::new(&robot),
            rec: Recorder::new(robot.n_segments(), sc.obstacles.len(), if record { ticks } else { 0 }, record),
            step: 0,
            ticks,
            finished: false,
            spheres: Vec::with_capacity(sc.obstacles.len()),
            body: None,
            tips: Vec::new(),
            y: vec![0.0; n3],
            goal,
            clearance: f64::INFINITY,
            tip_error: f64::NAN,
            placed: vec![None; sc.obstacles.len()],
            goal_override: None,
            plant,
            robot,
            sc: sc.clone(),
        })
    }

    pub fn scenario(&self) -> &Scenario {
        &self.sc
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Ticks done so far.
    pub fn tick(&self) -> usize {
        self.step
    }

    /// Time of the next tick \[s\].
    pub fn time(&self) -> f64 {
        self.step as f64 * self.sc.dt
    }

    /// No tick left: the duration is over, or the last goal was reached and held with
    /// `stop_at_goal`.
    pub fn done(&self) -> bool {
        self.finished || self.step >= self.ticks
    }

    /// The plant's name.
    pub fn plant_name(&self) -> &str {
        self.plant.name()
    }

    /// True tendon deviations (3N) \[m\], as measured on the plant.
    pub fn q(&self) -> &[f64] {
        self.plant.q()
    }

    /// The true spheres of the last observed tick.
    pub fn spheres(&self) -> &[Sphere] {
        &self.spheres
    }

    /// True segment ends of the last observed tick \[m\].
    pub fn tips(&self) -> &[Vector3<f64>] {
        &self.tips
    }

    /// Tip readings (3N) of the last observed tick \[m\].
    pub fn readings(&self) -> &[f64] {
        &self.y
    }

    /// The active goal of the last observed tick \[m\].
    pub fn goal(&self) -> Vector3<f64> {
        self.goal
    }

    /// Clearance \[m\] and tip error \[m\] of the last applied tick, on the true body.
    pub fn clearance(&self) -> f64 {
        self.clearance
    }

    pub fn tip_error(&self) -> f64 {
        self.tip_error
    }

    /// The recorded arrays so far.
    pub fn camera_map(&self) -> Option<&CameraMap> {
        self.map.as_ref()
    }

    pub fn recorder(&self) -> &Recorder {
        &self.rec
    }

    /// Puts sphere `k` at `center` \[m\] from the next tick on (its scripted motion stops);
    /// None gives it back its motion.
    pub fn place_obstacle(&mut self, k: usize, center: Option<Vector3<f64>>) -> Result<()> {
        let n = self.placed.len();
        let slot = self.placed.get_mut(k).ok_or_else(|| Error::InvalidArgument {
            name: "obstacle".into(),
            expected: format!("an index below {n}"),
            got: k.to_string(),
        })?;
        if let Some(c) = center {
            if !c.iter().all(|v| v.is_finite() && v.abs() <= 1e6) {
                return Err(Error::InvalidArgument { name: "center".into(), expected: "3 finite coordinates within 1e6 m".into(), got: format!("{c:?}") });
            }
        }
        *slot = center;
        Ok(())
    }

    /// Gives every sphere back its scripted motion.
    pub fn restore_obstacles(&mut self) {
        self.placed.iter_mut().for_each(|p| *p = None);
    }

    /// Holds the goal at `goal` \[m\] from the next tick on; None follows the scenario's goals again.
    pub fn set_goal(&mut self, goal: Option<Vector3<f64>>) -> Result<()> {
        if let Some(g) = goal {
            if !g.iter().all(|v| v.is_finite() && v.abs() <= 1e6) {
                return Err(Error::InvalidArgument { name: "goal".into(), expected: "3 finite coordinates within 1e6 m".into(), got: format!("{g:?}") });
            }
        }
        self.goal_override = goal;
        Ok(())
    }

    /// Replaces the `[sensor]` table (validated) from the next tick on; the camera keeps its
    /// settings (a camera added or removed needs a new session).
    pub fn set_sensor(&mut self, spec: SensorSpec) -> Result<()> {
        spec.validate()?;
        if spec.camera != self.sc.sensor.camera || spec.cameras != self.sc.sensor.cameras || spec.map != self.sc.sensor.map {
            return Err(Error::InvalidArgument {
                name: "sensor.camera".into(),
                expected: "the session's camera (start a new session to change it)".into(),
                got: "a changed camera".into(),
            });
        }
        self.tip_sensor = TipSensor::from_spec(&spec);
        self.obs_sensor = ObstacleSensor::from_spec(&self.robot, &spec);
        self.sc.sensor = spec;
        Ok(())
    }

    /// What the sensors report at this tick: the true body read from the plant, tip readings
    /// with noise (and faults), the goal, and the obstacles sensed from the true body.
    pub fn observe(&mut self) -> Result<Observation> {
        if self.done() {
            return Err(Error::InvalidArgument {
                name: "session".into(),
                expected: "a tick left (the run is over)".into(),
                got: format!("tick {}", self.step),
            });
        }
        let t = self.time();
        self.spheres.clear();
        for (o, placed) in self.sc.obstacles.iter().zip(&self.placed) {
            let mut s = o.sphere_at(t);
            if let Some(c) = placed {
                s.center = *c;
            }
            self.spheres.push(s);
        }
        let body = self.plant.body(&self.robot)?;
        self.tips = body.tips(&self.robot);
        self.tip_sensor.read(&self.tips, &mut self.rng, &mut self.y);
        self.faults.tips(t, &mut self.y);
        let (goal, goal_velocity) = match self.goal_override {
            Some(g) => (g, Vector3::zeros()),
            None => self.goals.target(t),
        };
        self.goal = goal;
        let mut seen = match (&mut self.map, &self.camera) {
            (Some(map), _) => map.sense(&self.robot, &body, &self.spheres, &self.shapes, t, &mut self.camera_rng)?,
            (None, Some(cam)) => cam.sense(&self.robot, &body, &self.spheres, &self.shapes, self.sc.sensor.voxel_size, &mut self.camera_rng)?,
            (None, None) => self.obs_sensor.sense(&self.robot, &body, &self.spheres, &mut self.rng),
        };
        self.faults.obstacles(&mut seen);
        self.body = Some(body);
        Ok(Observation { t, seen, goal, goal_velocity })
    }

    /// Judges and records the observed tick, then hands the command `u` (3N) \[m/s\] to the
    /// actuators (faults on the way) and moves the plant over dt. `estimate`: what the controller
    /// knew this tick (None when it runs elsewhere). Returns whether a tick is left.
    pub fn apply(&mut self, u: &[f64], estimate: Option<EstimateSample<'_>>) -> Result<bool> {
        let n3 = self.robot.n_tendons();
        if u.len() != n3 || u.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidArgument { name: "u".into(), expected: format!("{n3} finite tendon rates [m/s]"), got: format!("{} values", u.len()) });
        }
        let body = self.body.take().ok_or_else(|| Error::InvalidArgument {
            name: "session".into(),
            expected: "observe() before apply()".into(),
            got: "apply() twice".into(),
        })?;
        let t = self.time();
        let n = self.robot.n_segments();
        self.tip_error = (self.tips[n - 1] - self.goal).norm();
        let mut clearance = body.sphere_clearance(&self.robot, &self.spheres, &self.clearance_sigmas);
        if !self.shapes.is_empty() {
            clearance = clearance.min(body.shapes_clearance(&self.robot, &self.shapes, &self.clearance_sigmas));
        }
        self.clearance = clearance;
        let sample = TickSample { t, q: self.plant.q(), body: &body, tips: &self.tips, clearance, tip_error: self.tip_error, estimate };
        self.acc.record(&self.robot, &sample);
        self.rec.record(&sample, u, &self.y, &self.goal, &self.spheres);

        self.goals.advance(t, self.tip_error, self.sc.goal_tolerance);
        self.step += 1;
        if self.sc.stop_at_goal && self.goals.finished(t) {
            self.finished = true;
            return Ok(false);
        }
        // Plant (eq. 11.8 on the constant-curvature plant) through the actuators.
        let applied = self.faults.actuate(t, u);
        self.plant.advance(&self.robot, applied, self.sc.dt)?;
        Ok(!self.done())
    }

    /// Adds the compute time of one controller tick \[s\] to the metrics.
    pub fn time_controller(&mut self, estimator_s: f64, navigator_s: Option<f64>) {
        self.acc.time(estimator_s, navigator_s);
    }

    /// The metrics so far (final once [`SimWorld::done`]); `ekf`: the run's estimator, when the
    /// controller ran in this process.
    pub fn metrics(&mut self, ekf: Option<&MultistageEkf>) -> Result<Metrics> {
        let position_goals = self.sc.goals.iter().filter(|g| g.is_position()).count();
        let plant_metrics = self.plant.metrics()?;
        let method = if ekf.is_some() { self.sc.navigator.method.name() } else { "external" };
        Ok(self.acc.finish(&RunSummary {
            method,
            seed: self.sc.seed,
            dt: self.sc.dt,
            n_segments: self.robot.n_segments(),
            ekf,
            goals: &self.goals,
            position_goals,
            tolerance: self.sc.goal_tolerance,
            plant: self.plant.name(),
            plant_metrics,
        }))
    }

    /// The recorded arrays, taken out of the world (it keeps recording into empty ones).
    pub fn take_recorder(&mut self) -> Recorder {
        let empty = Recorder::new(self.robot.n_segments(), self.sc.obstacles.len(), 0, self.rec.full);
        std::mem::replace(&mut self.rec, empty)
    }
}
