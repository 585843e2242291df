//! `Scenario`: a validated scenario file (TOML, JSON or plain Python data).

use continuum_nav_sim::Scenario;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::convert::{err, to_py, Real};
use crate::robot::PyRobot;

/// A scenario (the TOML file format), validated.
#[pyclass(name = "Scenario", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
pub struct PyScenario {
    pub inner: Scenario,
}

fn read(path: &std::path::Path) -> PyResult<String> {
    std::fs::read_to_string(path).map_err(|e| PyValueError::new_err(format!("{}: cannot read ({e})", path.display())))
}

/// The path behind `source` if it is a path object, or a one-line string naming a file.
fn as_path(py: Python<'_>, source: &Bound<'_, PyAny>, suffixes: &[&str]) -> PyResult<Option<std::path::PathBuf>> {
    let path_type = py.import("pathlib")?.getattr("PurePath")?;
    if source.is_instance(&path_type)? {
        return Ok(Some(source.extract()?));
    }
    let s: String = source.extract().map_err(|_| PyTypeError::new_err("source: expected scenario text or a path"))?;
    let one_line = !s.contains('\n') && !s.contains('=') && !s.trim_start().starts_with('{');
    Ok((one_line && suffixes.iter().any(|x| s.ends_with(x))).then(|| s.into()))
}

#[pymethods]
impl PyScenario {
    /// From TOML text, or from the path of a TOML file.
    #[staticmethod]
    fn from_toml(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = match as_path(py, source, &[".toml"])? {
            Some(p) => read(&p)?,
            None => source.extract()?,
        };
        Ok(PyScenario { inner: Scenario::from_toml(&text).map_err(err)? })
    }
    /// From JSON text (the plain-data form).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(PyScenario { inner: Scenario::from_json(text).map_err(err)? })
    }
    /// From a scenario file, TOML or JSON (by its first character), or from such text.
    #[staticmethod]
    fn from_file(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text = match as_path(py, source, &[".toml", ".json"])? {
            Some(p) => read(&p)?,
            None => source.extract()?,
        };
        Ok(PyScenario { inner: Scenario::from_text(&text).map_err(err)? })
    }
    /// From a dict with the keys of the TOML format.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        if !d.is_instance_of::<pyo3::types::PyDict>() {
            return Err(PyTypeError::new_err(format!("scenario: expected a dict, got {}", d.get_type().name()?)));
        }
        crate::convert::reject_complex(d, "").map_err(|e| PyValueError::new_err(format!("scenario: {}", e.value(d.py()))))?;
        let mut de = pythonize::Depythonizer::from_object(d);
        // Types first (a bool read as 1, a number as a bool), then the values.
        let inner = Scenario::deserialize_unvalidated(&mut de).map_err(err)?;
        crate::convert::reject_coerced_bools(d, &to_py(d.py(), &inner)?, "").map_err(|e| PyValueError::new_err(format!("scenario: {}", e.value(d.py()))))?;
        inner.validate().map_err(err)?;
        Ok(PyScenario { inner })
    }
    fn to_json(&self) -> PyResult<String> {
        self.inner.to_json().map_err(err)
    }
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml().map_err(err)
    }
    /// Plain dict with every key, defaults filled in.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner)
    }
    #[getter]
    fn name(&self) -> String {
        self.inner.name.clone()
    }
    #[getter]
    fn description(&self) -> String {
        self.inner.description.clone()
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration
    }
    #[getter]
    fn seed(&self) -> u64 {
        self.inner.seed
    }
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.navigator.method.name()
    }
    /// The simulated plant: "constant-curvature" or "cosserat".
    #[getter]
    fn plant(&self) -> &'static str {
        self.inner.plant.model.name()
    }
    #[getter]
    fn goal_tolerance(&self) -> f64 {
        self.inner.goal_tolerance
    }
    /// The estimator's measurement variance R \[m^2\]: `estimator.measurement_noise`, or the
    /// tip sensor's noise squared when unset.
    #[getter]
    fn measurement_variance(&self) -> f64 {
        self.inner.measurement_variance()
    }
    /// Number of ticks a full run has.
    #[getter]
    fn n_ticks(&self) -> usize {
        self.inner.n_ticks()
    }
    fn robot(&self) -> PyResult<PyRobot> {
        Ok(PyRobot { inner: self.inner.robot.build().map_err(err)? })
    }
    /// The scenario's goal sequence, at its start.
    fn goal_sequence(&self) -> PyResult<PyGoalSequence> {
        Ok(PyGoalSequence { inner: continuum_nav_sim::GoalSequence::new(self.inner.goals.clone()).map_err(err)? })
    }
    /// The scenario's estimator (its `[estimator]` table, the sensor noise and initial estimate).
    fn estimator(&self) -> PyResult<crate::estimation::PyEkf> {
        let robot = self.inner.robot.build().map_err(err)?;
        Ok(crate::estimation::PyEkf { inner: continuum_nav_sim::build_estimator(&self.inner, &robot).map_err(err)? })
    }
    /// The scenario's navigator (its `[navigator]` table), heading for the first goal.
    fn navigator(&self) -> PyResult<crate::navigation::PyNavigator> {
        let robot = self.inner.robot.build().map_err(err)?;
        let goals = continuum_nav_sim::GoalSequence::new(self.inner.goals.clone()).map_err(err)?;
        let (g0, _) = goals.target(0.0);
        Ok(crate::navigation::PyNavigator { inner: continuum_nav_core::Navigator::new(robot, self.inner.navigator.clone(), g0, self.inner.dt).map_err(err)? })
    }
    fn __repr__(&self) -> String {
        format!("Scenario(name={:?}, method={:?}, duration={})", self.inner.name, self.inner.navigator.method.name(), self.inner.duration)
    }
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<'_, PyScenario>>().is_ok_and(|o| o.inner == self.inner)
    }
}

/// A time argument \[s\] within +-MAX_TIME (a NaN or huge time would give a NaN goal).
fn time(t: Real) -> PyResult<f64> {
    let t = t.get("t")?;
    if t.abs() <= crate::sim::MAX_TIME {
        Ok(t)
    } else {
        Err(PyValueError::new_err(format!("t: expected a time within +-{:e} s, got {t:e}", crate::sim::MAX_TIME)))
    }
}

/// The goal sequence of a scenario (its `[[goals]]`), stepped by the caller: for loops that run
/// outside `simulate` (the ROS 2 sim node, the Cosserat plant, the live view).
#[pyclass(name = "GoalSequence", module = "continuum_nav._core")]
pub struct PyGoalSequence {
    inner: continuum_nav_sim::GoalSequence,
}

#[pymethods]
impl PyGoalSequence {
    /// Position (3,) [m] and velocity (3,) [m/s] of the active goal at time t [s].
    #[allow(clippy::type_complexity)]
    fn target<'py>(&self, py: Python<'py>, t: Real) -> PyResult<(Bound<'py, numpy::PyArrayDyn<f64>>, Bound<'py, numpy::PyArrayDyn<f64>>)> {
        let t = time(t)?;
        let (p, v) = self.inner.target(t);
        Ok((crate::convert::out(py, p.iter().copied().collect(), &[3])?, crate::convert::out(py, v.iter().copied().collect(), &[3])?))
    }
    /// Records this tick's tip error [m] and moves on to the next goal when due.
    fn advance(&mut self, t: Real, tip_error: Real, tolerance: Real) -> PyResult<()> {
        let t = time(t)?;
        let (tip_error, tolerance) = (tip_error.get("tip_error")?, tolerance.get("tolerance")?);
        if tip_error.is_nan() || tip_error < 0.0 {
            return Err(PyValueError::new_err(format!("tip_error: expected a non-negative distance [m], got {tip_error}")));
        }
        if !(tolerance.is_finite() && tolerance > 0.0) {
            return Err(PyValueError::new_err(format!("tolerance: expected a positive finite distance [m], got {tolerance}")));
        }
        self.inner.advance(t, tip_error, tolerance);
        Ok(())
    }
    /// Whether the run may stop: on the last goal, reached and held.
    fn finished(&self, t: Real) -> PyResult<bool> {
        Ok(self.inner.finished(time(t)?))
    }
    /// Index of the active goal.
    #[getter]
    fn index(&self) -> usize {
        self.inner.index()
    }
    /// For every goal, the time [s] it was first reached (position goals), or None.
    #[getter]
    fn reached(&self) -> Vec<Option<f64>> {
        self.inner.reached.clone()
    }
}
