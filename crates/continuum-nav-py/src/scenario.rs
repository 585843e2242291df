//! `Scenario`: a validated scenario file (TOML, JSON or plain Python data).

use continuum_nav_sim::Scenario;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::convert::{err, to_py};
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
        let mut de = pythonize::Depythonizer::from_object(d);
        Ok(PyScenario { inner: Scenario::deserialize_from(&mut de).map_err(err)? })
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
    /// Number of ticks a full run has.
    #[getter]
    fn n_ticks(&self) -> usize {
        self.inner.n_ticks()
    }
    fn robot(&self) -> PyResult<PyRobot> {
        Ok(PyRobot { inner: self.inner.robot.build().map_err(err)? })
    }
    fn __repr__(&self) -> String {
        format!("Scenario(name={:?}, method={:?}, duration={})", self.inner.name, self.inner.navigator.method.name(), self.inner.duration)
    }
    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<'_, PyScenario>>().is_ok_and(|o| o.inner == self.inner)
    }
}
