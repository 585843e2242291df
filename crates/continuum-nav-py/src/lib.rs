//! PyO3 bindings of continuum-nav: the extension module `continuum_nav._core`.
//!
//! Only glue lives here, one module per concern: conversions ([`convert`]), the robot, the
//! estimator, obstacles, the navigator, scenarios and the simulation. No numerics.

mod controller;
mod convert;
mod estimation;
mod map;
mod navigation;
mod obstacles;
mod robot;
mod scenario;
mod session;
mod sim;
mod tracking;

use pyo3::prelude::*;

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<robot::PyRobot>()?;
    m.add_class::<estimation::PyEkf>()?;
    m.add_class::<obstacles::PySpheres>()?;
    m.add_class::<obstacles::PyPointCloud>()?;
    m.add_class::<navigation::PyNavigator>()?;
    m.add_class::<navigation::PySupervisor>()?;
    m.add_class::<scenario::PyScenario>()?;
    m.add_class::<scenario::PyGoalSequence>()?;
    m.add_class::<sim::PySimResult>()?;
    m.add_class::<session::PySession>()?;
    m.add_class::<controller::PyController>()?;
    m.add_class::<tracking::PySphereTracker>()?;
    m.add_class::<map::PyVoxelMap>()?;
    m.add_function(wrap_pyfunction!(navigation::magnetic_force, m)?)?;
    m.add_function(wrap_pyfunction!(navigation::electric_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(sim::simulate, m)?)?;
    m.add_function(wrap_pyfunction!(sim::spheres_at, m)?)?;
    m.add_function(wrap_pyfunction!(sim::clearance, m)?)?;
    m.add("ARRAY_FIELDS", sim::ARRAY_FIELDS.to_vec())?;
    m.add("METHODS", continuum_nav_core::Method::ALL.iter().map(|x| x.name()).collect::<Vec<_>>())?;
    m.add("HEALTH_FLAGS", continuum_nav_core::HealthFlags::NAMES.to_vec())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
