//! `MultistageEKF`: the multistage extended Kalman filter of Algorithm 1.

use continuum_nav_core as core;
use core::estimation::DEFAULT_MEASUREMENT_NOISE;
use core::{Acquisition, EkfSettings, EstimatorConfig, HealthConfig, HealthFlags, InitState};
use nalgebra::DMatrix;
use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{arr, bad_shape, err, opt_real, out, shape_str, to_py, Real};
use crate::robot::PyRobot;

fn noise_matrix(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<DMatrix<f64>> {
    if obj.extract::<f64>().is_ok() {
        return Ok(DMatrix::identity(n, n) * obj.extract::<Real>()?.get(name)?);
    }
    let a = arr(obj, name)?;
    let expected = format!("a scalar variance, ({n},) diagonal or ({n}, {n}) matrix");
    let m = match a.shape.as_slice() {
        [] => DMatrix::identity(n, n) * a.data[0],
        [k] if *k == n => DMatrix::from_diagonal(&nalgebra::DVector::from_vec(a.data)),
        [r, c] if *r == n && *c == n => DMatrix::from_row_slice(n, n, &a.data),
        s => return Err(PyValueError::new_err(format!("{name}: expected {expected}, got shape {}", shape_str(s)))),
    };
    Ok(m)
}

/// The multistage extended Kalman filter of Algorithm 1.
#[pyclass(name = "MultistageEKF", module = "continuum_nav._core")]
pub struct PyEkf {
    pub inner: core::MultistageEkf,
}

#[pymethods]
impl PyEkf {
    #[new]
    #[pyo3(signature = (robot, dt=Real::new(0.01), process_noise=None, measurement_noise=None, threshold=None, *, initial_covariance=None, init_state="arc", outlier_gate=None, acquisition="reacquire", error_smoothing=None, all_segments=false, clamp=true, x0=None, health=None))]
    #[pyo3(
        text_signature = "(robot, dt=0.01, process_noise=None, measurement_noise=None, threshold=None, *, initial_covariance=None, init_state='arc', outlier_gate=None, acquisition='reacquire', error_smoothing=None, all_segments=False, clamp=True, x0=None, health=None)"
    )]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &PyRobot,
        dt: Real,
        process_noise: Option<&Bound<'_, PyAny>>,
        measurement_noise: Option<&Bound<'_, PyAny>>,
        threshold: Option<Real>,
        initial_covariance: Option<Real>,
        init_state: &str,
        outlier_gate: Option<Real>,
        acquisition: &str,
        error_smoothing: Option<Real>,
        all_segments: bool,
        clamp: bool,
        x0: Option<&Bound<'_, PyAny>>,
        health: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        // Every default comes from the estimator's own config (one source of truth).
        let d = EstimatorConfig::default();
        let dt = dt.get("dt")?;
        let (threshold, initial_covariance) = (opt_real(threshold, "threshold")?, opt_real(initial_covariance, "initial_covariance")?);
        let (outlier_gate, error_smoothing) = (opt_real(outlier_gate, "outlier_gate")?, opt_real(error_smoothing, "error_smoothing")?);
        let r = robot.inner.clone();
        let n3 = r.n_tendons();
        let mut s = EkfSettings::new(n3, dt, d.process_noise, DEFAULT_MEASUREMENT_NOISE, threshold.unwrap_or(d.threshold));
        if let Some(q) = process_noise {
            s.process_noise = noise_matrix(q, "process_noise", n3)?;
        }
        if let Some(m) = measurement_noise {
            s.measurement_noise = noise_matrix(m, "measurement_noise", n3)?;
        }
        s.initial_covariance = initial_covariance.unwrap_or(d.initial_covariance);
        s.init_state = InitState::parse(init_state).map_err(err)?;
        s.outlier_gate = outlier_gate.unwrap_or(d.outlier_gate);
        s.acquisition = Acquisition::parse(acquisition).map_err(err)?;
        s.error_smoothing = error_smoothing.unwrap_or(d.error_smoothing);
        s.all_segments = all_segments;
        s.clamp = clamp;
        if let Some(h) = health {
            crate::convert::reject_complex(h.as_any(), "health")?;
            let mut de = pythonize::Depythonizer::from_object(h.as_any());
            s.health = serde_path_to_error::deserialize::<_, HealthConfig>(&mut de).map_err(|e| {
                let path = e.path().to_string();
                let at = if path.is_empty() || path == "." { String::new() } else { format!(".{path}") };
                PyValueError::new_err(format!("health{at}: {}", e.inner().to_string().replace('`', "'")))
            })?;
            // pythonize reads any truthy value as a bool ("no" as true): only a bool is one.
            crate::convert::reject_coerced_bools(h.as_any(), &to_py(h.py(), &s.health)?, "health")?;
        }
        let x0 = match x0 {
            Some(x) => {
                let a = arr(x, "x0")?;
                if a.shape != [n3] {
                    return Err(bad_shape("x0", &format!("({n3},)"), &a.shape));
                }
                a.data
            }
            None => vec![0.0; n3],
        };
        Ok(PyEkf { inner: core::MultistageEkf::new(r, s, &x0).map_err(err)? })
    }

    /// One tick: u (3N,) the rate applied over the last tick \[m/s\]; y (N, 3) tip readings \[m\]
    /// (a NaN row is a missing reading). Returns the new estimate (3N,).
    fn step<'py>(&mut self, py: Python<'py>, u: &Bound<'py, PyAny>, y: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n = self.inner.robot().n_segments();
        let n3 = 3 * n;
        let ua = arr(u, "u")?;
        if ua.shape != [n3] {
            return Err(bad_shape("u", &format!("({n3},)"), &ua.shape));
        }
        let ya = arr(y, "y")?;
        if ya.shape != [n, 3] && ya.shape != [n3] {
            return Err(bad_shape("y", &format!("({n}, 3)"), &ya.shape));
        }
        let x = self.inner.step(&ua.data, &ya.data).map_err(err)?.to_vec();
        out(py, x, &[n3])
    }

    /// Estimated tendon deviations (3N,) \[m\].
    #[getter]
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let x = self.inner.state().to_vec();
        let n = x.len();
        out(py, x, &[n])
    }
    #[setter]
    fn set_state(&mut self, x: &Bound<'_, PyAny>) -> PyResult<()> {
        let a = arr(x, "state")?;
        self.inner.set_state(&a.data).map_err(err)
    }
    /// Covariance (3N, 3N) \[m^2\]; zero outside the active block.
    #[getter]
    fn covariance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let p = self.inner.covariance();
        let n = p.nrows();
        // nalgebra is column-major; the transpose of a symmetric matrix is itself, but copy
        // explicitly row-major so asymmetry (if any) is never hidden.
        let data: Vec<f64> = (0..n).flat_map(|r| (0..n).map(move |c| p[(r, c)])).collect();
        out(py, data, &[n, n])
    }
    #[getter]
    fn active_segments(&self) -> usize {
        self.inner.active_segments()
    }
    #[getter]
    fn ready(&self) -> bool {
        self.inner.ready()
    }
    /// Max over active tips of the smoothed tip residual \[m\] (inf before the first reading).
    #[getter]
    fn error(&self) -> f64 {
        self.inner.error()
    }
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }
    /// Step counts at which each segment joined.
    #[getter]
    fn join_steps(&self) -> Vec<usize> {
        self.inner.join_steps().to_vec()
    }
    #[getter]
    fn ready_step(&self) -> Option<usize> {
        self.inner.ready_step()
    }
    /// Per segment: whether its tip's readings are gated yet (acquisition='reacquire': once the
    /// estimate met the threshold with it active; 'gated': always).
    #[getter]
    fn acquired(&self) -> Vec<bool> {
        let gated = self.inner.settings().acquisition == Acquisition::Gated;
        self.inner.acquired().iter().map(|a| gated || *a).collect()
    }
    /// Readings rejected by the outlier gate.
    #[getter]
    fn rejected(&self) -> usize {
        self.inner.rejected()
    }
    /// No health flag raised on the last step.
    #[getter]
    fn healthy(&self) -> bool {
        self.inner.healthy()
    }
    /// Ready and healthy: the estimate may be navigated on (else the navigator's safe mode).
    #[getter]
    fn trusted(&self) -> bool {
        self.inner.trusted()
    }
    /// The health monitor: `flags` (name -> raised on the last step), `counts` (name -> steps
    /// raised), `reinits` (covariance re-initialisations after lockouts), `mean_nis` (mean NIS of
    /// the accepted readings over the window, NaN without any), `healthy`, `config`, and the
    /// isolation: `stuck_tendons` (3N flags: found stuck, held fixed), `excluded_sensors` (N
    /// flags: excluded from the update as biased), `unhandled` (a flag raised that isolation has
    /// not dealt with: safe mode), `actuator_model` (None, or the identified lag `tau` \[s\] and
    /// rate `cap` \[m/s\], inf: none; docs/faults.md).
    #[getter]
    fn health<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        health_dict(py, &self.inner)
    }
    /// Drops the held health flags (stuck_sensor, biased_sensor, actuator) at once and forgets
    /// their evidence (after a fault was dealt with); they also drop by themselves `hold_ticks`
    /// ticks after their evidence clears.
    fn reset_health(&mut self) {
        self.inner.reset_health();
    }
    /// Acquisition trials of copies of this filter (its settings and current estimate; this one
    /// is not advanced), run in Rust: trial i holds the robot at centers\[i\] (n, 3N) \[m\], or with
    /// amplitude > 0 swings tendon j as center_j + amplitude sin(2 pi t / period + 2 pi j / 3N),
    /// for steps ticks under tip noise of sigma noise \[m\] drawn from seeds\[i\] (n,). Returns a
    /// dict of (n,) arrays: final_tip_error (worst tip, estimate vs truth, at the end) \[m\],
    /// ready_step (first step count at which the filter was ready; -1: never), ready_at_end,
    /// reinits (re-initialisations after lockouts), rejected (readings the gate rejected).
    #[pyo3(signature = (centers, seeds, *, steps=1000, noise=Real::new(1e-3), amplitude=Real::new(0.0), period=Real::new(4.0)))]
    #[pyo3(text_signature = "(self, centers, seeds, *, steps=1000, noise=0.001, amplitude=0.0, period=4.0)")]
    #[allow(clippy::too_many_arguments)]
    fn trials<'py>(
        &self,
        py: Python<'py>,
        centers: &Bound<'py, PyAny>,
        seeds: Vec<u64>,
        steps: usize,
        noise: Real,
        amplitude: Real,
        period: Real,
    ) -> PyResult<Bound<'py, PyDict>> {
        use continuum_nav_sim::acquisition::{acquisition_trial, TrialSpec};
        let n3 = self.inner.robot().n_tendons();
        let c = arr(centers, "centers")?;
        if c.shape.len() != 2 || c.shape[1] != n3 || c.shape[0] != seeds.len() {
            return Err(bad_shape("centers", &format!("({}, {n3}) (one row per seed)", seeds.len()), &c.shape));
        }
        let spec = TrialSpec { steps, noise: noise.get("noise")?, amplitude: amplitude.get("amplitude")?, period: period.get("period")? };
        let proto = &self.inner;
        let rows = c.data.chunks(n3).zip(&seeds).map(|(q, s)| acquisition_trial(proto, q, *s, &spec)).collect::<core::Result<Vec<_>>>().map_err(err)?;
        let n = rows.len();
        let d = PyDict::new(py);
        d.set_item("final_tip_error", out(py, rows.iter().map(|r| r.final_tip_error).collect(), &[n])?)?;
        d.set_item("ready_step", numpy::PyArray1::from_vec(py, rows.iter().map(|r| r.first_ready_step.map_or(-1, |v| v as i64)).collect()))?;
        d.set_item("ready_at_end", numpy::PyArray1::from_vec(py, rows.iter().map(|r| r.ready_at_end).collect()))?;
        d.set_item("reinits", numpy::PyArray1::from_vec(py, rows.iter().map(|r| r.reinits as i64).collect()))?;
        d.set_item("rejected", numpy::PyArray1::from_vec(py, rows.iter().map(|r| r.rejected as i64).collect()))?;
        Ok(d)
    }
    fn __repr__(&self) -> String {
        format!(
            "MultistageEKF(active_segments={}, ready={}, error={:.3e}, steps={})",
            self.inner.active_segments(),
            self.inner.ready(),
            self.inner.error(),
            self.inner.steps()
        )
    }
}

/// The health report of `ekf` as a dict (see `MultistageEKF.health`).
pub(crate) fn health_dict<'py>(py: Python<'py>, ekf: &continuum_nav_core::MultistageEkf) -> PyResult<Bound<'py, PyDict>> {
    let h = ekf.health();
    let flags = PyDict::new(py);
    let counts = PyDict::new(py);
    for ((name, v), c) in HealthFlags::NAMES.iter().zip(h.flags().values()).zip(h.counts()) {
        flags.set_item(name, v)?;
        counts.set_item(name, c)?;
    }
    let d = PyDict::new(py);
    d.set_item("healthy", h.flags().healthy())?;
    d.set_item("flags", flags)?;
    d.set_item("counts", counts)?;
    d.set_item("reinits", h.reinits())?;
    d.set_item("mean_nis", h.mean_nis())?;
    d.set_item("stuck_tendons", h.stuck_tendons().to_vec())?;
    d.set_item("excluded_sensors", h.excluded_sensors().to_vec())?;
    d.set_item("unhandled", h.unhandled())?;
    match h.actuator_model() {
        Some(m) => {
            let am = PyDict::new(py);
            am.set_item("tau", m.tau)?;
            am.set_item("cap", m.cap)?;
            d.set_item("actuator_model", am)?;
        }
        None => d.set_item("actuator_model", py.None())?,
    }
    d.set_item("noise_scale", h.noise_scale())?;
    d.set_item("adapted_ticks", h.adapted_ticks())?;
    d.set_item("config", to_py(py, h.config())?)?;
    Ok(d)
}
