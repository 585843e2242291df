//! `simulate` and its `SimResult`, built in Rust; the world model the benchmark needs (obstacle
//! centres over time, body clearance).

use continuum_nav_core::obstacles::closest_contacts;
use continuum_nav_core::Method;
use continuum_nav_sim::scenario::ObstacleSpec;
use continuum_nav_sim::{body_clearance, run, RunOptions, SimResult};
use numpy::{PyArray1, PyArrayDyn};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{arr, bad_shape, err, out, states, to_py, Int};
use crate::robot::PyRobot;
use crate::scenario::PyScenario;

/// Names of the per-tick arrays of a [`PySimResult`], in order.
pub const ARRAY_FIELDS: [&str; 16] = [
    "t",
    "q_true",
    "q_est",
    "commands",
    "measurements",
    "tips_true",
    "tips_est",
    "goals",
    "spheres",
    "clearance",
    "tip_error",
    "ready",
    "active_segments",
    "mode",
    "healthy",
    "margin",
];

/// A simulated run: T ticks, N segments, K spheres of the scenario.
#[pyclass(name = "SimResult", module = "continuum_nav._core", frozen)]
pub struct PySimResult {
    arrays: Py<PyDict>,
    metrics: Py<PyDict>,
    scenario: Py<PyScenario>,
    recorded: bool,
    n_ticks: usize,
}

/// The Python result of a finished run.
pub fn build_result(py: Python<'_>, r: SimResult) -> PyResult<PySimResult> {
    let a = r.arrays;
    let t = a.len();
    let (n, k) = (a.n_segments, a.n_spheres);
    let d = PyDict::new(py);
    d.set_item("clearance", out(py, a.clearance, &[t])?)?;
    if a.full {
        d.set_item("t", out(py, a.t, &[t])?)?;
        d.set_item("q_true", out(py, a.q_true, &[t, 3 * n])?)?;
        d.set_item("q_est", out(py, a.q_est, &[t, 3 * n])?)?;
        d.set_item("commands", out(py, a.commands, &[t, 3 * n])?)?;
        d.set_item("measurements", out(py, a.measurements, &[t, n, 3])?)?;
        d.set_item("tips_true", out(py, a.tips_true, &[t, n, 3])?)?;
        d.set_item("tips_est", out(py, a.tips_est, &[t, n, 3])?)?;
        d.set_item("goals", out(py, a.goals, &[t, 3])?)?;
        d.set_item("spheres", out(py, a.spheres, &[t, k, 4])?)?;
        d.set_item("tip_error", out(py, a.tip_error, &[t])?)?;
        d.set_item("ready", PyArray1::from_vec(py, a.ready))?;
        d.set_item("active_segments", PyArray1::from_vec(py, a.active_segments))?;
        d.set_item("mode", PyArray1::from_vec(py, a.mode))?;
        d.set_item("healthy", PyArray1::from_vec(py, a.healthy))?;
        d.set_item("margin", out(py, a.margin, &[t])?)?;
    }
    let metrics = to_py(py, &r.metrics)?.cast_into::<PyDict>()?.unbind();
    Ok(PySimResult { arrays: d.unbind(), metrics, scenario: Py::new(py, PyScenario { inner: r.scenario })?, recorded: a.full, n_ticks: t })
}

impl PySimResult {
    fn array(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        match self.arrays.bind(py).get_item(name)? {
            Some(v) => Ok(v.unbind()),
            None => Err(PyValueError::new_err(format!("{name}: not recorded (this run kept the metrics and clearance only: simulate(..., record=False))"))),
        }
    }
}

#[pymethods]
impl PySimResult {
    /// (T,) time \[s\].
    #[getter]
    fn t(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "t")
    }
    /// (T, 3N) true tendon deviations \[m\] at the start of each tick.
    #[getter]
    fn q_true(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "q_true")
    }
    /// (T, 3N) estimated tendon deviations \[m\] after the tick's EKF step.
    #[getter]
    fn q_est(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "q_est")
    }
    /// (T, 3N) tendon rates u_k \[m/s\] applied during the tick.
    #[getter]
    fn commands(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "commands")
    }
    /// (T, N, 3) tip sensor readings \[m\]; a NaN row is a missing reading.
    #[getter]
    fn measurements(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "measurements")
    }
    /// (T, N, 3) true tip positions \[m\].
    #[getter]
    fn tips_true(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "tips_true")
    }
    /// (T, N, 3) estimated tip positions \[m\].
    #[getter]
    fn tips_est(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "tips_est")
    }
    /// (T, 3) active goal \[m\].
    #[getter]
    fn goals(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "goals")
    }
    /// (T, K, 4) obstacle spheres (x, y, z, r) \[m\], ground truth.
    #[getter]
    fn spheres(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "spheres")
    }
    /// (T,) least body clearance \[m\] on the true state (+inf without obstacles); always kept.
    #[getter]
    fn clearance(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "clearance")
    }
    /// (T,) |p_tip(q_true) - goal| \[m\].
    #[getter]
    fn tip_error(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "tip_error")
    }
    /// (T,) whether the estimator had converged (navigation active).
    #[getter]
    fn ready(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "ready")
    }
    /// (T,) number of segments in the estimate.
    #[getter]
    fn active_segments(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "active_segments")
    }
    /// (T,) navigator mode: 0 navigate, 1 hold, 2 retreat (safe mode, docs/safety.md).
    #[getter]
    fn mode(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "mode")
    }
    /// (T,) no estimator health flag raised.
    #[getter]
    fn healthy(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "healthy")
    }
    /// (T,) margin the safety filter's rows kept \[m\]: `barrier_margin`, or the estimate's 3-sigma
    /// backbone error when larger (docs/safety.md item 4); NaN without an estimate.
    #[getter]
    fn margin(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        self.array(py, "margin")
    }
    /// The scalar metrics (docs/design.md "Metrics").
    #[getter]
    fn metrics<'py>(&self, py: Python<'py>) -> Bound<'py, PyDict> {
        self.metrics.bind(py).clone()
    }
    /// The scenario that ran (with the method and seed actually used).
    #[getter]
    fn scenario(&self, py: Python<'_>) -> Py<PyScenario> {
        self.scenario.clone_ref(py)
    }
    #[getter]
    fn method(&self, py: Python<'_>) -> &'static str {
        self.scenario.bind(py).get().inner.navigator.method.name()
    }
    #[getter]
    fn seed(&self, py: Python<'_>) -> u64 {
        self.scenario.bind(py).get().inner.seed
    }
    /// Whether every array was recorded (else only `clearance`).
    #[getter]
    fn recorded(&self) -> bool {
        self.recorded
    }
    #[getter]
    fn n_ticks(&self) -> usize {
        self.n_ticks
    }
    /// The robot of the scenario.
    #[getter]
    fn robot(&self, py: Python<'_>) -> PyResult<PyRobot> {
        Ok(PyRobot { inner: self.scenario.bind(py).get().inner.robot.build().map_err(err)? })
    }
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let m = self.metrics.bind(py);
        let get = |k: &str| -> PyResult<String> { Ok(m.get_item(k)?.map(|v| v.repr().map(|r| r.to_string())).transpose()?.unwrap_or_default()) };
        Ok(format!(
            "Result(method={:?}, ticks={}, collided={}, reached={}, min_clearance={})",
            self.method(py),
            self.n_ticks,
            get("collided")?,
            get("reached")?,
            get("min_clearance")?
        ))
    }
}

/// Runs a scenario in Rust (no per-tick FFI, the GIL released); `record=False` keeps only the
/// metrics and the clearance series (sweeps).
#[pyfunction]
#[pyo3(signature = (scenario, method=None, seed=None, record=true))]
pub fn simulate(py: Python<'_>, scenario: &PyScenario, method: Option<&str>, seed: Option<Int>, record: bool) -> PyResult<PySimResult> {
    let seed = seed.map(|s| s.seed("seed")).transpose()?;
    let method = method.map(Method::parse).transpose().map_err(err)?;
    let sc = scenario.inner.clone();
    let r = py.detach(move || run(&sc, RunOptions { method, seed, record })).map_err(err)?;
    build_result(py, r)
}

/// Largest time magnitude \[s\] the world functions take (a periodic motion's phase stays
/// accurate and finite; a scenario lasts at most 1e6 s).
pub const MAX_TIME: f64 = 1e9;

/// Spheres of the world at times `t` \[s\]: (T, K, 4) rows x, y, z, r \[m\]. `obstacles`: a
/// Scenario or a list of `[[obstacles]]` dicts (static, waypoints or sinusoid).
#[pyfunction]
pub fn spheres_at<'py>(py: Python<'py>, obstacles: &Bound<'py, PyAny>, t: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let owned: Vec<ObstacleSpec>;
    let obs: &[ObstacleSpec] = if let Ok(sc) = obstacles.cast::<PyScenario>() {
        owned = sc.get().inner.obstacles.clone();
        &owned
    } else {
        crate::convert::reject_complex(obstacles, "obstacles").map_err(|e| PyValueError::new_err(e.value(py).to_string()))?;
        let mut de = pythonize::Depythonizer::from_object(obstacles);
        owned = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            PyValueError::new_err(format!("obstacles{}: {}", if path == "." { String::new() } else { path }, e.inner().to_string().replace('`', "'")))
        })?;
        continuum_nav_sim::Scenario::validate_obstacles(&owned).map_err(err)?;
        // A wrong-typed key of a table is a ValueError, as every other file key error.
        crate::convert::reject_coerced_bools(obstacles, &to_py(py, &owned)?, "obstacles").map_err(|e| PyValueError::new_err(e.value(py).to_string()))?;
        &owned
    };
    let ts = arr(t, "t")?;
    if let Some(bad) = ts.data.iter().find(|v| !(v.abs() <= MAX_TIME)) {
        return Err(PyValueError::new_err(format!("t: expected times within +-{MAX_TIME:e} s, got {bad:e}")));
    }
    if ts.shape.len() > 1 {
        return Err(bad_shape("t", "(T,)", &ts.shape));
    }
    let data: Vec<f64> = ts
        .data
        .iter()
        .flat_map(|&t| {
            obs.iter().flat_map(move |o| {
                let c = o.center_at(t);
                [c.x, c.y, c.z, o.radius]
            })
        })
        .collect();
    out(py, data, &[ts.data.len(), obs.len(), 4])
}

/// Least body clearance \[m\] of state(s) `q` (3N,) or (T, 3N) to `spheres` (K, 4): body points at
/// `points_per_segment` samples per segment, refined on the continuous backbone when `refine`.
#[pyfunction]
#[pyo3(signature = (robot, q, spheres, points_per_segment=Int::new(20), refine=true))]
#[pyo3(text_signature = "(robot, q, spheres, points_per_segment=20, refine=True)")]
pub fn clearance<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    q: &Bound<'py, PyAny>,
    spheres: &Bound<'py, PyAny>,
    points_per_segment: Int,
    refine: bool,
) -> PyResult<Bound<'py, PyAny>> {
    let r = &robot.inner;
    let points_per_segment = crate::robot::check_points_per_segment(points_per_segment)?;
    let (qs, pre) = states(r, q, "q")?;
    let s = arr(spheres, "spheres")?;
    let rows = match s.shape.as_slice() {
        [_, 4] | [0] => s.data,
        other => return Err(bad_shape("spheres", "(K, 4) rows x, y, z, r", other)),
    };
    let obs = continuum_nav_core::Obstacles::from_rows(&rows, &[]).map_err(err)?;
    let sigmas = r.backbone_sigmas(points_per_segment);
    let one = |q: &[f64]| -> f64 {
        if refine {
            body_clearance(r, q, &obs.spheres, &sigmas)
        } else {
            let frames = r.frames(q, false);
            closest_contacts(r, &frames, &obs, &sigmas, false).iter().map(|c| c.clearance).fold(f64::INFINITY, f64::min)
        }
    };
    let values: Vec<f64> = qs.iter().map(|q| one(q)).collect();
    if pre.is_empty() {
        Ok(pyo3::types::PyFloat::new(py, values[0]).into_any())
    } else {
        Ok(out(py, values, &pre)?.into_any())
    }
}
