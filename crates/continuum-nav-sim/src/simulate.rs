//! The closed loop run to the end in one call: a [`Session`] stepped until its scenario is over.

use continuum_nav_core::{Method, Result};

pub use crate::controller::build_estimator;
use crate::scenario::Scenario;
use crate::session::Session;
pub use crate::session::{RunOptions, SimResult};

/// Runs a whole scenario. `method` overrides the scenario's navigator method; `seed` its seed.
pub fn simulate(sc: &Scenario, method: Option<Method>, seed: Option<u64>) -> Result<SimResult> {
    run(sc, RunOptions { method, seed, record: true })
}

/// Runs a whole scenario with `options` on the constant-curvature plant.
pub fn run(sc: &Scenario, options: RunOptions) -> Result<SimResult> {
    Session::new(sc, options)?.run()
}
