//! The controller half of the closed loop, the same on every plant and driver (the simulated
//! session, the live view, the ROS 2 navigator node): the multistage EKF on the tip readings,
//! the sphere tracker on the sensed obstacles (velocities and memory), and the supervisor's
//! command (the navigator on a trusted estimate, else its safe mode on the dead-reckoned state).

use std::time::Instant;

use nalgebra::Vector3;

use continuum_nav_core::navigation::config::{NavigatorConfig, PHYSICAL_ESCAPE, PHYSICAL_SLACK_BAND};
use continuum_nav_core::navigation::{CommandInfo, Mode};
use continuum_nav_core::obstacles::Obstacles;
use continuum_nav_core::{MultistageEkf, Navigator, Result, Robot, SphereTracker, Supervisor};

use crate::plant::PlantModel;
use crate::scenario::Scenario;

/// What one controller tick did, besides the command.
#[derive(Debug, Clone)]
pub struct ControlTick {
    pub info: CommandInfo,
    /// Wall time of the estimator step \[s\].
    pub estimator_s: f64,
    /// Wall time of the navigator's command \[s\] when it navigated (None in safe mode).
    pub navigator_s: Option<f64>,
}

/// Estimator, tracker, supervisor and navigator of one robot, stepped once per tick.
#[derive(Debug, Clone)]
pub struct Controller {
    pub ekf: MultistageEkf,
    pub nav: Navigator,
    pub tracker: SphereTracker,
    pub supervisor: Supervisor,
    dt: f64,
    /// Whether the plant is the navigator's own model (constant curvature): resolves the
    /// navigator's `measured_approach = "auto"`.
    plant_is_model: bool,
    /// The command of the last tick (3N) \[m/s\]: the input of the next prediction.
    u: Vec<f64>,
}

/// The navigator's settings with `measured_approach = "auto"` and an absent `slack_band` and
/// `escape` resolved for the plant.
fn resolve(config: NavigatorConfig, plant_is_model: bool) -> NavigatorConfig {
    let slack_band = Some(config.slack_band.unwrap_or(if plant_is_model { 0.0 } else { PHYSICAL_SLACK_BAND }));
    let escape = Some(config.escape.unwrap_or(plant_is_model || PHYSICAL_ESCAPE));
    NavigatorConfig { measured_approach: config.measured_approach.resolved(plant_is_model), slack_band, escape, ..config }
}

/// Builds the estimator of a scenario.
pub fn build_estimator(sc: &Scenario, robot: &Robot) -> Result<MultistageEkf> {
    let n3 = robot.n_tendons();
    let mut settings = sc.estimator.settings(n3, sc.dt, sc.measurement_variance());
    let plant_is_model = sc.plant.model == PlantModel::ConstantCurvature;
    settings.health.model_error_from = settings.health.model_error_from.resolved(plant_is_model);
    let x0 = if sc.initial.q_estimate.is_empty() { vec![0.0; n3] } else { sc.initial.q_estimate.clone() };
    MultistageEkf::new(robot.clone(), settings, &x0)
}

impl Controller {
    /// The controller of a validated scenario, aiming at `goal` \[m\] first.
    pub fn from_scenario(sc: &Scenario, robot: &Robot, goal: Vector3<f64>) -> Result<Self> {
        let ekf = build_estimator(sc, robot)?;
        let plant_is_model = sc.plant.model == PlantModel::ConstantCurvature;
        let nav = Navigator::new(robot.clone(), resolve(sc.navigator.clone(), plant_is_model), goal, sc.dt)?;
        let tracker = SphereTracker::new(sc.tracker.clone())?;
        let supervisor = Supervisor::new(ekf.state(), sc.dt)?;
        Ok(Controller { ekf, nav, tracker, supervisor, dt: sc.dt, plant_is_model, u: vec![0.0; robot.n_tendons()] })
    }

    /// Control period \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The command of the last tick (3N) \[m/s\].
    pub fn command(&self) -> &[f64] {
        &self.u
    }

    /// Replaces the navigator's settings (validated; the old navigator stays on an error). Its
    /// goal and goal velocity carry over.
    pub fn set_navigator(&mut self, config: NavigatorConfig) -> Result<()> {
        let mut nav = Navigator::new(self.nav.robot().clone(), resolve(config, self.plant_is_model), self.nav.goal, self.dt)?;
        nav.goal_velocity = self.nav.goal_velocity;
        self.nav = nav;
        Ok(())
    }

    /// One tick: the EKF step on the readings `y` (3N, NaN rows missing) with the last tick's
    /// command as its input, the tracker on the sensed obstacles `seen` (velocities filled in,
    /// remembered spheres appended), then the supervisor's command toward `goal` moving at
    /// `goal_velocity`.
    pub fn tick(&mut self, y: &[f64], seen: &mut Obstacles, goal: Vector3<f64>, goal_velocity: Vector3<f64>) -> Result<ControlTick> {
        let t0 = Instant::now();
        self.ekf.step(&self.u, y)?;
        let estimator_s = t0.elapsed().as_secs_f64();
        self.nav.goal = goal;
        self.nav.goal_velocity = goal_velocity;
        self.tracker.update(seen, self.dt, None)?;
        let t1 = Instant::now();
        let info = self.supervisor.command(&self.ekf, &mut self.nav, seen, &mut self.u)?;
        let navigator_s = (info.mode == Mode::Navigate).then(|| t1.elapsed().as_secs_f64());
        Ok(ControlTick { info, estimator_s, navigator_s })
    }
}
