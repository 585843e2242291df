//! `Controller`: the controller half of the one loop (estimator, tracker, supervisor,
//! navigator) for a loop closed elsewhere (the ROS 2 navigator node).

use continuum_nav_core as core;
use continuum_nav_sim::session::scenario_for;
use continuum_nav_sim::{Controller, GoalSequence, RunOptions};
use nalgebra::Vector3;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{arr, bad_shape, err, out, to_py, vec3};
use crate::scenario::PyScenario;

/// Estimator, sphere tracker, supervisor and navigator of a scenario, stepped once per tick:
/// the same objects, in the same order, as in `Session.step`.
#[pyclass(name = "Controller", module = "continuum_nav._core")]
pub struct PyController {
    inner: Controller,
    n: usize,
}

#[pymethods]
impl PyController {
    /// The controller of `scenario` (its method overridden when given), aiming at the scenario's
    /// first goal.
    #[new]
    #[pyo3(signature = (scenario, method=None))]
    fn new(scenario: &PyScenario, method: Option<&str>) -> PyResult<Self> {
        let method = method.map(core::Method::parse).transpose().map_err(err)?;
        let sc = scenario_for(&scenario.inner, &RunOptions { method, seed: None, record: false }).map_err(err)?;
        let robot = sc.robot.build().map_err(err)?;
        let (goal, _) = GoalSequence::new(sc.goals.clone()).map_err(err)?.target(0.0);
        let inner = Controller::from_scenario(&sc, &robot, goal).map_err(err)?;
        Ok(PyController { inner, n: robot.n_segments() })
    }

    /// One tick: readings `y` (N, 3) [m] (NaN rows missing), the sensed `obstacles` (Spheres,
    /// PointCloud, a list of them, or None), the goal (3,) [m] and its velocity (3,) [m/s]
    /// (default: the current goal, at rest). Returns (u (3N,) [m/s], command info).
    #[pyo3(signature = (y, obstacles=None, goal=None, goal_velocity=None))]
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        y: &Bound<'py, PyAny>,
        obstacles: Option<&Bound<'py, PyAny>>,
        goal: Option<&Bound<'py, PyAny>>,
        goal_velocity: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyDict>)> {
        let (n, n3) = (self.n, 3 * self.n);
        let ya = arr(y, "y")?;
        if ya.shape != [n, 3] && ya.shape != [n3] {
            return Err(bad_shape("y", &format!("({n}, 3)"), &ya.shape));
        }
        let mut seen = crate::obstacles::obstacles(obstacles)?;
        let g = goal.map(|g| vec3(g, "goal")).transpose()?.unwrap_or(self.inner.nav.goal);
        let v = goal_velocity.map(|g| vec3(g, "goal_velocity")).transpose()?.unwrap_or_else(Vector3::zeros);
        let tick = self.inner.tick(&ya.data, &mut seen, g, v).map_err(err)?;
        Ok((out(py, self.inner.command().to_vec(), &[n3])?.into_any(), crate::navigation::info_dict(py, &tick.info)?))
    }

    /// Estimated tendon deviations (3N,) [m].
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(out(py, self.inner.ekf.state().to_vec(), &[3 * self.n])?.into_any())
    }
    /// The command of the last tick (3N,) [m/s].
    #[getter]
    fn command<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(out(py, self.inner.command().to_vec(), &[3 * self.n])?.into_any())
    }
    /// The estimate has converged over every segment.
    #[getter]
    fn ready(&self) -> bool {
        self.inner.ekf.ready()
    }
    /// No health flag is raised.
    #[getter]
    fn healthy(&self) -> bool {
        self.inner.ekf.healthy()
    }
    /// Segments in the estimate.
    #[getter]
    fn active_segments(&self) -> usize {
        self.inner.ekf.active_segments()
    }
    /// The navigator's goal [m].
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(out(py, self.inner.nav.goal.iter().copied().collect(), &[3])?.into_any())
    }
    /// The navigator's settings (the [navigator] keys, method included).
    #[getter]
    fn navigator<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.nav.config())
    }
    /// The estimator's health report (flags, counts, re-initialisations).
    #[getter]
    fn health<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(crate::estimation::health_dict(py, &self.inner.ekf)?.into_any())
    }
    /// Clears the estimator's health flags and their evidence (the estimate is kept).
    fn reset_health(&mut self) {
        self.inner.ekf.reset_health();
    }
    /// Replaces the navigator: `method` (default: the current one) and [navigator] keys as
    /// keywords (the others keep their values); validated, the old one stays on an error.
    #[pyo3(signature = (method=None, **gains))]
    fn set_navigator(&mut self, py: Python<'_>, method: Option<&str>, gains: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let config = crate::navigation::config_updated(py, self.inner.nav.config(), method, gains)?;
        self.inner.set_navigator(config).map_err(err)
    }
    fn __repr__(&self) -> String {
        format!("Controller(method={:?}, ready={})", self.inner.nav.config().method.name(), self.inner.ekf.ready())
    }
}
