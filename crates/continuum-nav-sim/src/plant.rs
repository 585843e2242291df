//! `[plant]`: which simulated robot the closed loop drives.

use serde::{Deserialize, Serialize};

use std::collections::BTreeMap;

use crate::body::TrueBody;
use crate::scenario::checks::{check_nonneg, check_pos, scenario_err};
use continuum_nav_core::{Result, Robot};

/// Which plant the closed loop drives.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PlantModel {
    /// The estimator's own model: `q += dt*u`, exact constant-curvature arcs (Rust, fast).
    #[default]
    ConstantCurvature,
    /// A Cosserat-rod tendon-driven robot (PyElastica, the optional `physics` extra; slow path).
    Cosserat,
    /// The quasi-static Cosserat rod of Rucker and Webster, solved by shooting in Rust each tick
    /// ([`crate::rod`]).
    CosseratStatic,
}

impl PlantModel {
    pub fn name(&self) -> &'static str {
        match self {
            PlantModel::ConstantCurvature => "constant-curvature",
            PlantModel::Cosserat => "cosserat",
            PlantModel::CosseratStatic => "cosserat-static",
        }
    }
}

/// `[plant]`: the simulated robot. The material keys are used by the Cosserat plants only
/// (`cosserat-static` reads `elements_per_segment` as RK4 steps per segment and has no damping).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlantSpec {
    pub model: PlantModel,
    /// Young's modulus of the rod \[Pa\].
    pub youngs_modulus: f64,
    /// Poisson ratio (shear modulus `E / (2 (1 + nu))`).
    pub poisson_ratio: f64,
    /// Density of the rod \[kg/m^3\].
    pub density: f64,
    /// Radius of the rod's cross-section \[m\]; 0: each segment's body radius.
    pub rod_radius: f64,
    /// Linear damping constant of the rod \[1/s\].
    pub damping: f64,
    /// Gravity along -z on or off.
    pub gravity: bool,
    /// Rod elements per segment.
    pub elements_per_segment: usize,
    /// Gain of the low-level tendon length controller: tension per metre of length error \[N/m\].
    pub tension_gain: f64,
    /// Largest tendon tension \[N\].
    pub max_tension: f64,
}

impl Default for PlantSpec {
    fn default() -> Self {
        PlantSpec {
            model: PlantModel::ConstantCurvature,
            youngs_modulus: 2e6,
            poisson_ratio: 0.5,
            density: 1100.0,
            rod_radius: 0.0,
            damping: 5.0,
            gravity: true,
            elements_per_segment: 10,
            tension_gain: 5e4,
            max_tension: 50.0,
        }
    }
}

impl PlantSpec {
    pub fn validate(&self) -> Result<()> {
        // Material constants are not scales of the loop: their own bound (steel is ~2e11 Pa).
        if !(self.youngs_modulus.is_finite() && self.youngs_modulus > 0.0 && self.youngs_modulus <= 1e12) {
            return Err(scenario_err("plant.youngs_modulus", "a positive number of pascals up to 1e12", self.youngs_modulus));
        }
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

/// The seam between the closed loop and the robot it drives (ros2_control's read()/write()):
/// the loop reads the true body once per tick and writes the tendon rates. The
/// constant-curvature plant is [`ConstantCurvaturePlant`]; a physical plant (the PyElastica
/// rod) implements this in Python through the binding.
pub trait Plant: Send + Sync {
    /// The plant's name in the metrics ("constant-curvature", "cosserat", ...).
    fn name(&self) -> &str;
    /// Tendon deviations of the true robot (3N) \[m\], as measured on it.
    fn q(&self) -> &[f64];
    /// The true body now (the tip trackers, the obstacle sensor, the camera and the clearance
    /// metric look at it).
    fn body(&mut self, robot: &Robot) -> Result<TrueBody>;
    /// Moves the robot under the tendon rates `u` (3N) \[m/s\] for `dt` \[s\].
    fn advance(&mut self, robot: &Robot, u: &[f64], dt: f64) -> Result<()>;
    /// The plant's own figures, added to the run's metrics by name.
    fn metrics(&mut self) -> Result<BTreeMap<String, f64>> {
        Ok(BTreeMap::new())
    }
}

/// The estimator's own model (eq. 11.8): `q += dt*u`, clamped to the tendon limits; the body is
/// the exact constant-curvature arcs of q.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantCurvaturePlant {
    q: Vec<f64>,
}

impl ConstantCurvaturePlant {
    /// Starts at the tendon state `q0` (3N) \[m\] of `robot`.
    pub fn new(robot: &Robot, q0: &[f64]) -> Result<Self> {
        robot.check_q("initial.q", q0)?;
        Ok(ConstantCurvaturePlant { q: q0.to_vec() })
    }
}

impl Plant for ConstantCurvaturePlant {
    fn name(&self) -> &str {
        PlantModel::ConstantCurvature.name()
    }

    fn q(&self) -> &[f64] {
        &self.q
    }

    fn body(&mut self, robot: &Robot) -> Result<TrueBody> {
        Ok(TrueBody::Arcs(robot.frames(&self.q, false)))
    }

    fn advance(&mut self, robot: &Robot, u: &[f64], dt: f64) -> Result<()> {
        for (q, u) in self.q.iter_mut().zip(u) {
            *q += dt * u;
        }
        robot.clamp_to_limits(&mut self.q);
        Ok(())
    }
}
