//! The closed loop of Fig. 11.6 as steps, the one loop of every world: sense -> estimate ->
//! supervise/navigate -> command -> plant -> metrics/record, with a [`Plant`] as the seam
//! (ros2_control's read()/write()). [`crate::simulate()`] is a session run to the end in one
//! call; the live view steps one per frame; a Python plant (the PyElastica rod) plugs in through
//! the binding.

use nalgebra::Vector3;

use continuum_nav_core::navigation::config::{NavigatorConfig, Profile};
use continuum_nav_core::navigation::CommandInfo;
use continuum_nav_core::obstacles::Obstacles;
use continuum_nav_core::{Error, Method, Result};

use crate::controller::Controller;
use crate::metrics::{EstimateSample, Metrics};
use crate::plant::{ConstantCurvaturePlant, Plant, PlantModel};
use crate::recorder::Recorder;
use crate::rod::CosseratStaticPlant;
use crate::scenario::Scenario;
use crate::sensor::SensorSpec;
use crate::world_loop::SimWorld;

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

/// The scenario that runs: `options`' method and seed applied, validated.
pub fn scenario_for(sc: &Scenario, options: &RunOptions) -> Result<Scenario> {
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
    Ok(used)
}

/// The error for a plant that only Python runs.
fn python_plant(model: PlantModel) -> Error {
    Error::Scenario(format!(
        "plant.model: '{}' is a plant implemented in Python (continuum_nav.physics): run it with continuum_nav.simulate or pass the plant to Session",
        model.name()
    ))
}

/// A closed-loop run that advances one tick at a time.
pub struct Session {
    world: SimWorld,
    controller: Controller,
    info: Option<CommandInfo>,
    seen: Obstacles,
}

impl Session {
    /// A session of `sc` on its own plant: the constant-curvature or the quasi-static Cosserat
    /// plant in Rust. A scenario whose `[plant]` is the PyElastica rod needs that plant ([`Session::with_plant`]; from Python,
    /// `continuum_nav.simulate` or `Session(scenario, plant=...)` brings the rod).
    pub fn new(sc: &Scenario, options: RunOptions) -> Result<Self> {
        let used = scenario_for(sc, &options)?;
        let robot = used.robot.build()?;
        let q0 = if used.initial.q.is_empty() { vec![0.0; robot.n_tendons()] } else { used.initial.q.clone() };
        let plant: Box<dyn Plant> = match used.plant.model {
            PlantModel::ConstantCurvature => Box::new(ConstantCurvaturePlant::new(&robot, &q0)?),
            PlantModel::CosseratStatic => Box::new(CosseratStaticPlant::new(&robot, &used.plant, &q0)?),
            PlantModel::Cosserat => return Err(python_plant(used.plant.model)),
        };
        Self::build(used, plant, options.record)
    }

    /// A session of `sc` driving `plant` (which must model the scenario's robot).
    pub fn with_plant(sc: &Scenario, options: RunOptions, plant: Box<dyn Plant>) -> Result<Self> {
        let used = scenario_for(sc, &options)?;
        Self::build(used, plant, options.record)
    }

    fn build(used: Scenario, plant: Box<dyn Plant>, record: bool) -> Result<Self> {
        let world = SimWorld::new(&used, plant, record)?;
        let controller = Controller::from_scenario(&used, world.robot(), world.goal())?;
        Ok(Session { world, controller, info: None, seen: Obstacles::default() })
    }

    /// The world half (plant, sensors, metrics).
    pub fn world(&self) -> &SimWorld {
        &self.world
    }

    pub fn world_mut(&mut self) -> &mut SimWorld {
        &mut self.world
    }

    /// The controller half (estimator, tracker, supervisor, navigator).
    pub fn controller(&self) -> &Controller {
        &self.controller
    }

    /// The navigator's report of the last tick.
    pub fn info(&self) -> Option<&CommandInfo> {
        self.info.as_ref()
    }

    /// What the controller saw in the last tick (after the tracker: velocities, memory).
    pub fn seen(&self) -> &Obstacles {
        &self.seen
    }

    /// No tick left.
    pub fn done(&self) -> bool {
        self.world.done()
    }

    /// One tick of the closed loop; returns whether a tick is left (false at once when none was).
    pub fn step(&mut self) -> Result<bool> {
        if self.world.done() {
            return Ok(false);
        }
        let mut obs = self.world.observe()?;
        let tick = self.controller.tick(self.world.readings(), &mut obs.seen, obs.goal, obs.goal_velocity)?;
        self.world.time_controller(tick.estimator_s, tick.navigator_s);
        let c = &self.controller;
        let q_hat = c.ekf.state();
        let est_frames = self.world.robot().frames(q_hat, false);
        let est_tips = self.world.robot().tips_from(&est_frames);
        let estimate = EstimateSample {
            q: q_hat,
            frames: &est_frames,
            tips: &est_tips,
            ready: c.ekf.ready(),
            active_segments: c.ekf.active_segments(),
            filtered: tick.info.filtered,
            infeasible: tick.info.infeasible,
            margin: tick.info.margin,
            mode: tick.info.mode,
            healthy: c.ekf.healthy(),
        };
        let more = self.world.apply(c.command(), Some(estimate))?;
        self.info = Some(tick.info);
        self.seen = obs.seen;
        Ok(more)
    }

    /// Up to `ticks` ticks; returns how many ran.
    pub fn advance(&mut self, ticks: usize) -> Result<usize> {
        let mut done = 0;
        while done < ticks && !self.world.done() {
            self.step()?;
            done += 1;
        }
        Ok(done)
    }

    /// Replaces the navigator's settings (method and gains; validated, the old one stays on an
    /// error).
    pub fn set_navigator(&mut self, config: NavigatorConfig) -> Result<()> {
        config.validate()?;
        self.controller.set_navigator(config)
    }

    /// Replaces the `[sensor]` settings from the next tick on.
    pub fn set_sensor(&mut self, spec: SensorSpec) -> Result<()> {
        self.world.set_sensor(spec)
    }

    /// The metrics so far (final once [`Session::done`]).
    pub fn metrics(&mut self) -> Result<Metrics> {
        self.world.metrics(Some(&self.controller.ekf))
    }

    /// Runs the remaining ticks and returns the result.
    pub fn run(mut self) -> Result<SimResult> {
        while self.step()? {}
        self.finish()
    }

    /// The result of the ticks run so far.
    pub fn finish(mut self) -> Result<SimResult> {
        self.take_result()
    }

    /// The result of the ticks run so far, keeping the session (its recorded arrays are
    /// handed over and start again empty).
    pub fn take_result(&mut self) -> Result<SimResult> {
        let metrics = self.metrics()?;
        let arrays = self.world.take_recorder();
        Ok(SimResult { scenario: self.world.scenario().clone(), arrays, metrics })
    }

    /// The goal the navigator aims at now \[m\].
    pub fn goal(&self) -> Vector3<f64> {
        self.controller.nav.goal
    }
}
