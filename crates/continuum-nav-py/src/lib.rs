//! PyO3 bindings of continuum-nav-core: the extension module `continuum_nav._core`.
//!
//! Only glue lives here: argument conversion and validation messages, numpy in and out, and the
//! mapping of core errors to Python exceptions. No numerics.

use continuum_nav_core as core;
use core::kinematics::Config;
use core::scenario::{InitState, Method, NavigatorSpec};
use nalgebra::{DMatrix, Vector3};
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

fn err(e: core::Error) -> PyErr {
    match e {
        core::Error::Numerical(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A float64 array copied out of any array-like: (shape, row-major data).
struct Arr {
    shape: Vec<usize>,
    data: Vec<f64>,
}

fn arr(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Arr> {
    if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        let shape = a.shape().to_vec();
        let data = match a.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => a.as_array().iter().copied().collect(),
        };
        return Ok(Arr { shape, data });
    }
    let np = obj.py().import("numpy")?;
    let conv = np.call_method1("ascontiguousarray", (obj, "float64")).map_err(|e| {
        PyValueError::new_err(format!("{name}: expected an array of numbers, got {} ({})", obj.get_type().name().map(|n| n.to_string()).unwrap_or_default(), e))
    })?;
    let a = conv.extract::<PyReadonlyArrayDyn<'_, f64>>()?;
    Ok(Arr { shape: a.shape().to_vec(), data: a.as_slice()?.to_vec() })
}

fn shape_str(s: &[usize]) -> String {
    format!("({})", s.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "))
}

fn bad_shape(name: &str, expected: &str, got: &[usize]) -> PyErr {
    PyValueError::new_err(format!("{name}: expected shape {expected}, got {}", shape_str(got)))
}

fn out<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, data).reshape(shape.to_vec())
}

/// Tendon states: (3N,) -> one state, (T, 3N) -> a batch. Returns (states, batch shape prefix).
fn states(robot: &core::Robot, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<Vec<f64>>, Vec<usize>)> {
    let a = arr(obj, name)?;
    let n3 = robot.n_tendons();
    let expected = format!("({n3},) or (T, {n3})");
    match a.shape.as_slice() {
        [m] if *m == n3 => Ok((vec![a.data], vec![])),
        [t, m] if *m == n3 => Ok((a.data.chunks_exact(n3).map(|c| c.to_vec()).collect(), vec![*t])),
        s => Err(bad_shape(name, &expected, s)),
    }
    .and_then(|(qs, prefix)| {
        for q in &qs {
            robot.check_q(name, q).map_err(err)?;
        }
        Ok((qs, prefix))
    })
}

/// Exactly one tendon state (3N,).
fn single_state(robot: &core::Robot, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (mut qs, pre) = states(robot, obj, "q")?;
    if !pre.is_empty() {
        return Err(bad_shape("q", &format!("({},)", robot.n_tendons()), &[pre[0], robot.n_tendons()]));
    }
    Ok(qs.remove(0))
}

/// sigma: a float -> scalar, array -> (M,).
fn sigmas(robot: &core::Robot, obj: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Option<Vec<usize>>)> {
    if let Ok(v) = obj.extract::<f64>() {
        robot.check_sigma("sigma", v).map_err(err)?;
        return Ok((vec![v], None));
    }
    let a = arr(obj, "sigma")?;
    if a.shape.len() != 1 {
        return Err(bad_shape("sigma", "() or (M,)", &a.shape));
    }
    for &s in &a.data {
        robot.check_sigma("sigma", s).map_err(err)?;
    }
    Ok((a.data, Some(a.shape)))
}

/// A multi-segment tendon-driven continuum robot (constant-curvature kinematics).
#[pyclass(name = "Robot", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
struct PyRobot {
    inner: core::Robot,
}

fn segment_from_dict(d: &Bound<'_, PyAny>, i: usize) -> PyResult<core::Segment> {
    let d = d.cast::<PyDict>().map_err(|_| PyTypeError::new_err(format!("segments[{i}]: expected a dict of segment parameters")))?;
    let get = |k: &str| -> PyResult<Option<f64>> {
        match d.get_item(k)? {
            Some(v) => Ok(Some(v.extract::<f64>().map_err(|_| PyValueError::new_err(format!("segments[{i}].{k}: expected a number")))?)),
            None => Ok(None),
        }
    };
    const KEYS: [&str; 6] = ["length", "tendon_offset", "radius", "tendon_min", "tendon_max", "rate_max"];
    for k in d.keys() {
        let k: String = k.extract()?;
        if !KEYS.contains(&k.as_str()) {
            return Err(PyValueError::new_err(format!("segments[{i}]: unknown key {k:?}, expected one of {KEYS:?}")));
        }
    }
    let need = |k: &str| -> PyResult<f64> { get(k)?.ok_or_else(|| PyValueError::new_err(format!("segments[{i}].{k}: missing"))) };
    let mut s = core::Segment::new(need("length")?, need("tendon_offset")?, get("radius")?.unwrap_or(0.0));
    if let Some(v) = get("tendon_min")? {
        s.tendon_min = v;
    }
    if let Some(v) = get("tendon_max")? {
        s.tendon_max = v;
    }
    if let Some(v) = get("rate_max")? {
        s.rate_max = v;
    }
    Ok(s)
}

fn segment_dict<'py>(py: Python<'py>, s: &core::Segment) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("length", s.length)?;
    d.set_item("tendon_offset", s.tendon_offset)?;
    d.set_item("radius", s.radius)?;
    d.set_item("tendon_min", s.tendon_min)?;
    d.set_item("tendon_max", s.tendon_max)?;
    d.set_item("rate_max", s.rate_max)?;
    Ok(d)
}

#[pymethods]
impl PyRobot {
    /// Robot from per-segment parameter dicts (base first): keys length, tendon_offset, radius
    /// and optionally tendon_min, tendon_max [m], rate_max [m/s].
    #[new]
    fn new(segments: &Bound<'_, PyAny>) -> PyResult<Self> {
        let list = segments.try_iter().map_err(|_| PyTypeError::new_err("segments: expected a list of dicts"))?;
        let mut segs = Vec::new();
        for (i, s) in list.enumerate() {
            segs.push(segment_from_dict(&s?, i)?);
        }
        Ok(PyRobot { inner: core::Robot::new(segs).map_err(err)? })
    }

    /// N identical segments. Limits default to +-15 % of length and 20 % of length per second.
    #[staticmethod]
    #[pyo3(signature = (segments=3, length=0.1, tendon_offset=0.01, radius=0.012, tendon_min=None, tendon_max=None, rate_max=None))]
    fn uniform(
        segments: i64,
        length: f64,
        tendon_offset: f64,
        radius: f64,
        tendon_min: Option<f64>,
        tendon_max: Option<f64>,
        rate_max: Option<f64>,
    ) -> PyResult<Self> {
        if segments <= 0 {
            return Err(PyValueError::new_err(format!("segments: expected a positive number of segments, got {segments}")));
        }
        let mut s = core::Segment::new(length, tendon_offset, radius);
        s.tendon_min = tendon_min.unwrap_or(s.tendon_min);
        s.tendon_max = tendon_max.unwrap_or(s.tendon_max);
        s.rate_max = rate_max.unwrap_or(s.rate_max);
        Ok(PyRobot { inner: core::Robot::new(vec![s; segments as usize]).map_err(err)? })
    }

    #[getter]
    fn n_segments(&self) -> usize {
        self.inner.n_segments()
    }
    #[getter]
    fn n_tendons(&self) -> usize {
        self.inner.n_tendons()
    }
    /// Per-segment parameters as a list of dicts.
    #[getter]
    fn segments<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self.inner.segments().iter().map(|s| segment_dict(py, s)).collect::<PyResult<Vec<_>>>()?;
        PyList::new(py, items)
    }
    /// (N,) nominal segment lengths [m].
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.segments().iter().map(|s| s.length).collect();
        let n = v.len();
        out(py, v, &[n])
    }
    /// (N,) body radii [m].
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.segments().iter().map(|s| s.radius).collect();
        let n = v.len();
        out(py, v, &[n])
    }
    /// (3N, 2) tendon deviation limits [min, max] [m].
    #[getter]
    fn tendon_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.segments().iter().flat_map(|s| [s.tendon_min, s.tendon_max, s.tendon_min, s.tendon_max, s.tendon_min, s.tendon_max]).collect();
        out(py, v, &[self.inner.n_tendons(), 2])
    }
    /// (3N,) tendon rate limits [m/s].
    #[getter]
    fn rate_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.segments().iter().flat_map(|s| [s.rate_max; 3]).collect();
        out(py, v, &[self.inner.n_tendons()])
    }

    /// Configuration of every segment: (N, 3) rows [kappa (1/m), phi (rad), s (m)].
    fn config<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let a = arr(q, "q")?;
        let n3 = self.inner.n_tendons();
        if a.shape != [n3] {
            return Err(bad_shape("q", &format!("({n3},)"), &a.shape));
        }
        let c = self.inner.config(&a.data).map_err(err)?;
        out(py, c.iter().flat_map(|c| [c.kappa, c.phi, c.s]).collect(), &[c.len(), 3])
    }

    /// Tendon deviations (3N,) realising a configuration (N, 3) [kappa, phi, s].
    fn tendons<'py>(&self, py: Python<'py>, config: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let a = arr(config, "config")?;
        let n = self.inner.n_segments();
        if a.shape != [n, 3] {
            return Err(bad_shape("config", &format!("({n}, 3)"), &a.shape));
        }
        let c: Vec<Config> = a.data.chunks_exact(3).map(|r| Config { kappa: r[0], phi: r[1], s: r[2] }).collect();
        let q = self.inner.tendons(&c).map_err(err)?;
        let m = q.len();
        out(py, q, &[m])
    }

    /// Position of body point(s) sigma in [0, N]: (3,) for a float, (M, 3) for an array.
    fn position<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, sigma: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q0 = single_state(&self.inner, q)?;
        let (sg, shape) = sigmas(&self.inner, sigma)?;
        let f = self.inner.frames(&q0, false);
        let data: Vec<f64> = sg.iter().flat_map(|&s| self.inner.pose_at(&f, s).p.iter().copied().collect::<Vec<_>>()).collect();
        match shape {
            None => out(py, data, &[3]),
            Some(_) => out(py, data, &[sg.len(), 3]),
        }
    }

    /// Backbone tangent(s) (unit, third column of R) at sigma: (3,) or (M, 3).
    fn tangent<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, sigma: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q0 = single_state(&self.inner, q)?;
        let (sg, shape) = sigmas(&self.inner, sigma)?;
        let f = self.inner.frames(&q0, false);
        let data: Vec<f64> = sg.iter().flat_map(|&s| self.inner.pose_at(&f, s).tangent().iter().copied().collect::<Vec<_>>()).collect();
        match shape {
            None => out(py, data, &[3]),
            Some(_) => out(py, data, &[sg.len(), 3]),
        }
    }

    /// Homogeneous pose(s) at sigma: (4, 4) or (M, 4, 4).
    fn pose<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, sigma: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q0 = single_state(&self.inner, q)?;
        let (sg, shape) = sigmas(&self.inner, sigma)?;
        let f = self.inner.frames(&q0, false);
        let data: Vec<f64> = sg.iter().flat_map(|&s| self.inner.pose_at(&f, s).to_matrix().concat()).collect();
        match shape {
            None => out(py, data, &[4, 4]),
            Some(_) => out(py, data, &[sg.len(), 4, 4]),
        }
    }

    /// Position Jacobian dp/dq at sigma: (3, 3N) or (M, 3, 3N).
    fn jacobian<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, sigma: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q0 = single_state(&self.inner, q)?;
        let n3 = self.inner.n_tendons();
        let (sg, shape) = sigmas(&self.inner, sigma)?;
        let f = self.inner.frames(&q0, true);
        let mut data = vec![0.0; sg.len() * 3 * n3];
        for (k, &s) in sg.iter().enumerate() {
            self.inner.pose_jacobian_at(&f, s, &mut data[k * 3 * n3..(k + 1) * 3 * n3]);
        }
        match shape {
            None => out(py, data, &[3, n3]),
            Some(_) => out(py, data, &[sg.len(), 3, n3]),
        }
    }

    /// Poses (M, 4, 4) and Jacobians (M, 3, 3N) at an array of sigmas, in one call.
    fn pose_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        sigma: &Bound<'py, PyAny>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)> {
        let q0 = single_state(&self.inner, q)?;
        let n3 = self.inner.n_tendons();
        let (sg, _) = sigmas(&self.inner, sigma)?;
        let f = self.inner.frames(&q0, true);
        let mut jac = vec![0.0; sg.len() * 3 * n3];
        let mut poses = Vec::with_capacity(16 * sg.len());
        for (k, &s) in sg.iter().enumerate() {
            let p = self.inner.pose_jacobian_at(&f, s, &mut jac[k * 3 * n3..(k + 1) * 3 * n3]);
            poses.extend(p.to_matrix().concat());
        }
        Ok((out(py, poses, &[sg.len(), 4, 4])?, out(py, jac, &[sg.len(), 3, n3])?))
    }

    /// Tip position of every segment: (N, 3) for q (3N,), (T, N, 3) for q (T, 3N).
    fn tips<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (qs, pre) = states(&self.inner, q, "q")?;
        let n = self.inner.n_segments();
        let mut data = Vec::with_capacity(qs.len() * n * 3);
        for q in &qs {
            let f = self.inner.frames(q, false);
            for p in self.inner.tips_from(&f) {
                data.extend(p.iter());
            }
        }
        let mut shape = pre;
        shape.extend([n, 3]);
        out(py, data, &shape)
    }

    /// Body coordinates of the backbone sampler: N*points_per_segment + 1 values in [0, N].
    #[pyo3(signature = (points_per_segment=10))]
    fn backbone_sigmas<'py>(&self, py: Python<'py>, points_per_segment: usize) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        if points_per_segment == 0 {
            return Err(PyValueError::new_err("points_per_segment: expected a positive count, got 0"));
        }
        let s = self.inner.backbone_sigmas(points_per_segment);
        let m = s.len();
        out(py, s, &[m])
    }

    /// Backbone points: (M, 3) for q (3N,), (T, M, 3) for q (T, 3N), M = N*pps + 1.
    #[pyo3(signature = (q, points_per_segment=10))]
    fn backbone<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, points_per_segment: usize) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        if points_per_segment == 0 {
            return Err(PyValueError::new_err("points_per_segment: expected a positive count, got 0"));
        }
        let (qs, pre) = states(&self.inner, q, "q")?;
        let sg = self.inner.backbone_sigmas(points_per_segment);
        let mut data = Vec::with_capacity(qs.len() * sg.len() * 3);
        for q in &qs {
            let f = self.inner.frames(q, false);
            for &s in &sg {
                data.extend(self.inner.pose_at(&f, s).p.iter());
            }
        }
        let mut shape = pre;
        shape.extend([sg.len(), 3]);
        out(py, data, &shape)
    }

    /// Arc lengths s_i (N,) for q (3N,), (T, N) for q (T, 3N) [m].
    fn arc_lengths<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let (qs, pre) = states(&self.inner, q, "q")?;
        let data: Vec<f64> = qs.iter().flat_map(|q| self.inner.arc_lengths(q)).collect();
        let mut shape = pre;
        shape.push(self.inner.n_segments());
        out(py, data, &shape)
    }

    fn __repr__(&self) -> String {
        let s = self.inner.segments();
        if s.windows(2).all(|w| w[0] == w[1]) {
            format!(
                "Robot.uniform(segments={}, length={}, tendon_offset={}, radius={})",
                s.len(),
                s[0].length,
                s[0].tendon_offset,
                s[0].radius
            )
        } else {
            format!("Robot(<{} segments>)", s.len())
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<'_, PyRobot>>().is_ok_and(|o| o.inner == self.inner)
    }
}

fn noise_matrix(obj: &Bound<'_, PyAny>, name: &str, n: usize) -> PyResult<DMatrix<f64>> {
    if let Ok(v) = obj.extract::<f64>() {
        return Ok(DMatrix::identity(n, n) * v);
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
struct PyEkf {
    inner: core::MultistageEkf,
}

#[pymethods]
impl PyEkf {
    #[new]
    #[pyo3(signature = (robot, dt=0.01, process_noise=None, measurement_noise=None, threshold=2e-3, *, initial_covariance=1e-4, init_state="arc", outlier_gate=30.0, error_smoothing=0.95, all_segments=false, clamp=true, x0=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &PyRobot,
        dt: f64,
        process_noise: Option<&Bound<'_, PyAny>>,
        measurement_noise: Option<&Bound<'_, PyAny>>,
        threshold: f64,
        initial_covariance: f64,
        init_state: &str,
        outlier_gate: f64,
        error_smoothing: f64,
        all_segments: bool,
        clamp: bool,
        x0: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let r = robot.inner.clone();
        let n3 = r.n_tendons();
        let mut s = core::EkfSettings::new(n3, dt, 1e-10, 1e-6, threshold);
        if let Some(q) = process_noise {
            s.process_noise = noise_matrix(q, "process_noise", n3)?;
        }
        if let Some(m) = measurement_noise {
            s.measurement_noise = noise_matrix(m, "measurement_noise", n3)?;
        }
        s.initial_covariance = initial_covariance;
        s.init_state = match init_state {
            "arc" => InitState::Arc,
            "straight" => InitState::Straight,
            other => return Err(PyValueError::new_err(format!("init_state: expected \"arc\" or \"straight\", got {other:?}"))),
        };
        s.outlier_gate = outlier_gate;
        s.error_smoothing = error_smoothing;
        s.all_segments = all_segments;
        s.clamp = clamp;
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

    /// One tick: u (3N,) the rate applied over the last tick [m/s]; y (N, 3) tip readings [m]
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

    /// Estimated tendon deviations (3N,) [m].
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
    /// Covariance (3N, 3N) [m^2]; zero outside the active block.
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
    /// Max over active tips of the smoothed tip residual [m] (inf before the first reading).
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
    /// Readings rejected by the outlier gate.
    #[getter]
    fn rejected(&self) -> usize {
        self.inner.rejected()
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

/// Spherical obstacles: (K, 4) rows x, y, z, r [m], optionally with (K, 3) centre velocities
/// [m/s] (used by the safety filter; zero when unknown).
#[pyclass(name = "Spheres", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
struct PySpheres {
    data: Vec<f64>,
    vel: Vec<f64>,
}

#[pymethods]
impl PySpheres {
    #[new]
    #[pyo3(signature = (spheres, velocities=None))]
    fn new(spheres: &Bound<'_, PyAny>, velocities: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
        let a = arr(spheres, "spheres")?;
        let data = match a.shape.as_slice() {
            [_, 4] => a.data,
            [4] => a.data,
            [0] => Vec::new(),
            s => return Err(bad_shape("spheres", "(K, 4) rows x, y, z, r", s)),
        };
        core::Obstacles::from_rows(&data, &[]).map_err(err)?;
        let k = data.len() / 4;
        let vel = match velocities {
            None => vec![0.0; 3 * k],
            Some(v) => {
                let v = arr(v, "velocities")?;
                if !(v.shape == [k, 3] || (k == 1 && v.shape == [3])) {
                    return Err(bad_shape("velocities", &format!("({k}, 3)"), &v.shape));
                }
                if v.data.iter().any(|x| !x.is_finite()) {
                    return Err(PyValueError::new_err("velocities: expected finite numbers"));
                }
                v.data
            }
        };
        Ok(PySpheres { data, vel })
    }
    /// (K, 3) centre velocities [m/s].
    #[getter]
    fn velocities<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.vel.clone(), &[self.vel.len() / 3, 3])
    }
    /// (K, 4) array.
    #[getter]
    fn array<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.data.clone(), &[self.data.len() / 4, 4])
    }
    fn __len__(&self) -> usize {
        self.data.len() / 4
    }
    fn __repr__(&self) -> String {
        format!("Spheres(<{} spheres>)", self.data.len() / 4)
    }
}

/// Obstacle points, e.g. sampled surfaces: (M, 3) [m].
#[pyclass(name = "PointCloud", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
struct PyPointCloud {
    data: Vec<f64>,
}

#[pymethods]
impl PyPointCloud {
    #[new]
    fn new(points: &Bound<'_, PyAny>) -> PyResult<Self> {
        let a = arr(points, "points")?;
        let data = match a.shape.as_slice() {
            [_, 3] => a.data,
            [0] => Vec::new(),
            s => return Err(bad_shape("points", "(M, 3)", s)),
        };
        core::Obstacles::from_rows(&[], &data).map_err(err)?;
        Ok(PyPointCloud { data })
    }
    /// (M, 3) array.
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.data.clone(), &[self.data.len() / 3, 3])
    }
    fn __len__(&self) -> usize {
        self.data.len() / 3
    }
    fn __repr__(&self) -> String {
        format!("PointCloud(<{} points>)", self.data.len() / 3)
    }
}

/// Collects Spheres / PointCloud / a list of them / None into core obstacles.
fn obstacles(obj: Option<&Bound<'_, PyAny>>) -> PyResult<core::Obstacles> {
    let mut spheres = Vec::new();
    let mut points = Vec::new();
    let mut vel = Vec::new();
    fn add(o: &Bound<'_, PyAny>, s: &mut Vec<f64>, p: &mut Vec<f64>, v: &mut Vec<f64>) -> PyResult<()> {
        if let Ok(x) = o.extract::<PyRef<'_, PySpheres>>() {
            s.extend(&x.data);
            v.extend(&x.vel);
        } else if let Ok(x) = o.extract::<PyRef<'_, PyPointCloud>>() {
            p.extend(&x.data);
        } else if o.is_none() {
        } else if let Ok(it) = o.try_iter() {
            for e in it {
                let e = e?;
                if e.extract::<PyRef<'_, PySpheres>>().is_err() && e.extract::<PyRef<'_, PyPointCloud>>().is_err() {
                    return Err(PyTypeError::new_err("obstacles: expected Spheres, PointCloud, a list of them, or None"));
                }
                add(&e, s, p, v)?;
            }
        } else {
            return Err(PyTypeError::new_err("obstacles: expected Spheres, PointCloud, a list of them, or None"));
        }
        Ok(())
    }
    if let Some(o) = obj {
        add(o, &mut spheres, &mut points, &mut vel)?;
    }
    let mut obs = core::Obstacles::from_rows(&spheres, &points).map_err(err)?;
    for (s, v) in obs.spheres.iter_mut().zip(vel.chunks_exact(3)) {
        s.velocity = Vector3::new(v[0], v[1], v[2]);
    }
    Ok(obs)
}

fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    let a = arr(obj, name)?;
    if a.shape != [3] {
        return Err(bad_shape(name, "(3,)", &a.shape));
    }
    if a.data.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}: expected finite numbers")));
    }
    Ok(Vector3::new(a.data[0], a.data[1], a.data[2]))
}

fn spec_from_kwargs(py: Python<'_>, method: &str, gains: Option<&Bound<'_, PyDict>>) -> PyResult<NavigatorSpec> {
    let d = PyDict::new(py);
    if let Some(g) = gains {
        d.update(g.as_mapping())?;
    }
    if d.contains("method")? {
        return Err(PyValueError::new_err("method: pass it as the method argument, not as a gain"));
    }
    d.set_item("method", method)?;
    let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
    serde_json::from_str::<NavigatorSpec>(&text).map_err(|e| PyValueError::new_err(format!("navigator: {}", e.to_string().replace('`', "'"))))
}

/// The reactive navigator: attraction at the tip plus electric or magnetic repulsion.
#[pyclass(name = "Navigator", module = "continuum_nav._core")]
struct PyNavigator {
    inner: core::Navigator,
}

#[pymethods]
impl PyNavigator {
    /// `gains` are the [navigator] keys of a scenario (gain, eta, rho0, c, rb, ...).
    #[new]
    #[pyo3(signature = (robot, method="magnetic", goal=None, dt=0.01, **gains))]
    fn new(py: Python<'_>, robot: &PyRobot, method: &str, goal: Option<&Bound<'_, PyAny>>, dt: f64, gains: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Method::parse(method).map_err(err)?;
        let spec = spec_from_kwargs(py, method, gains)?;
        let goal = match goal {
            Some(g) => vec3(g, "goal")?,
            None => {
                let n = robot.inner.n_segments() as f64;
                robot.inner.pose(&vec![0.0; robot.inner.n_tendons()], n).map_err(err)?.p
            }
        };
        Ok(PyNavigator { inner: core::Navigator::new(robot.inner.clone(), spec, goal, dt).map_err(err)? })
    }

    /// Goal of the tip (3,) [m].
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.inner.goal.iter().copied().collect(), &[3])
    }
    #[setter]
    fn set_goal(&mut self, g: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.goal = vec3(g, "goal")?;
        Ok(())
    }
    /// Velocity of the goal (3,) [m/s], fed forward when `feedforward` is on.
    #[getter]
    fn goal_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.inner.goal_velocity.iter().copied().collect(), &[3])
    }
    #[setter]
    fn set_goal_velocity(&mut self, g: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner.goal_velocity = vec3(g, "goal_velocity")?;
        Ok(())
    }
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.spec.method.name()
    }
    /// The navigator's settings as a dict (the [navigator] keys).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let text = serde_json::to_string(&self.inner.spec).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
        py.import("json")?.call_method1("loads", (text,))
    }
    /// Body coordinates of the points subjected to potentials.
    #[getter]
    fn psp_sigmas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let s = self.inner.psp_sigmas().to_vec();
        let n = s.len();
        out(py, s, &[n])
    }

    /// Tendon rates (3N,) [m/s] for the state q among obstacles (Spheres, PointCloud, a list, None).
    #[pyo3(signature = (q, obstacles=None))]
    fn command<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, obstacles: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        Ok(self.command_info(py, q, obstacles)?.0)
    }

    /// Like `command`, plus a dict: v_goal, v_obs (3,), contact (sigma, body, surface,
    /// clearance) or None, filtered (the safety filter acted).
    #[pyo3(signature = (q, obstacles=None))]
    fn command_info<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyDict>)> {
        let n3 = self.inner.robot().n_tendons();
        let a = arr(q, "q")?;
        if a.shape != [n3] {
            return Err(bad_shape("q", &format!("({n3},)"), &a.shape));
        }
        let obs = self::obstacles(obstacles)?;
        let mut u = vec![0.0; n3];
        let info = self.inner.command(&a.data, &obs, &mut u).map_err(err)?;
        let d = PyDict::new(py);
        d.set_item("v_goal", out(py, info.v_goal.iter().copied().collect(), &[3])?)?;
        d.set_item("v_obs", out(py, info.v_obs.iter().copied().collect(), &[3])?)?;
        d.set_item("filtered", info.filtered)?;
        match info.contact {
            Some(c) => {
                let cd = PyDict::new(py);
                cd.set_item("sigma", c.sigma)?;
                cd.set_item("body", out(py, c.body.iter().copied().collect(), &[3])?)?;
                cd.set_item("surface", out(py, c.surface.iter().copied().collect(), &[3])?)?;
                cd.set_item("clearance", c.clearance)?;
                d.set_item("contact", cd)?;
            }
            None => d.set_item("contact", py.None())?,
        }
        Ok((out(py, u, &[n3])?, d))
    }

    fn __repr__(&self) -> String {
        let g = self.inner.goal;
        format!("Navigator(method={:?}, goal=({}, {}, {}))", self.inner.spec.method.name(), g[0], g[1], g[2])
    }
}

/// The magnetic force of eq. 11.18 with shadow current l_o = -l_a (eq. 11.20) and the
/// 90-degree special case; r_o: obstacle relative to the robot point (3,), l_a: unit tangent.
#[pyfunction]
#[pyo3(signature = (r_o, l_a, c=1.0, rb=0.04, collinear_tol=0.02, prefer=None))]
fn magnetic_force<'py>(
    py: Python<'py>,
    r_o: &Bound<'py, PyAny>,
    l_a: &Bound<'py, PyAny>,
    c: f64,
    rb: f64,
    collinear_tol: f64,
    prefer: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let r = vec3(r_o, "r_o")?;
    let l = vec3(l_a, "l_a")?;
    let n = l.norm();
    if (n - 1.0).abs() > 1e-6 {
        return Err(PyValueError::new_err(format!("l_a: expected a unit vector, got norm {n}")));
    }
    let pref = match prefer {
        Some(p) => vec3(p, "prefer")?,
        None => Vector3::x(),
    };
    let f = core::fields::magnetic(&r, &l, c, rb, collinear_tol, &pref);
    out(py, f.iter().copied().collect(), &[3])
}

/// Electric repulsive velocity of eq. 11.12 at clearance rho along the unit vector `away`.
#[pyfunction]
#[pyo3(signature = (rho, away, eta=1.0, rho0=0.04, max_speed=f64::INFINITY))]
fn electric_velocity<'py>(py: Python<'py>, rho: f64, away: &Bound<'py, PyAny>, eta: f64, rho0: f64, max_speed: f64) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let a = vec3(away, "away")?;
    let v = core::fields::electric(rho, &a, eta, rho0, max_speed);
    out(py, v.iter().copied().collect(), &[3])
}

/// A scenario (the TOML file format), validated.
#[pyclass(name = "Scenario", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
struct PyScenario {
    inner: core::Scenario,
}

#[pymethods]
impl PyScenario {
    /// From TOML text, or from the path of a TOML file.
    #[staticmethod]
    fn from_toml(py: Python<'_>, source: &Bound<'_, PyAny>) -> PyResult<Self> {
        let path_type = py.import("pathlib")?.getattr("PurePath")?;
        let is_path = source.is_instance(&path_type)?;
        let text: String = if is_path {
            let p: std::path::PathBuf = source.extract()?;
            std::fs::read_to_string(&p).map_err(|e| PyValueError::new_err(format!("{}: cannot read ({e})", p.display())))?
        } else {
            let s: String = source.extract().map_err(|_| PyTypeError::new_err("source: expected TOML text or a path"))?;
            if !s.contains('\n') && !s.contains('=') && s.ends_with(".toml") {
                std::fs::read_to_string(&s).map_err(|e| PyValueError::new_err(format!("{s}: cannot read ({e})")))?
            } else {
                s
            }
        };
        Ok(PyScenario { inner: core::Scenario::from_toml(&text).map_err(err)? })
    }
    /// From JSON text (the plain-data form).
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        Ok(PyScenario { inner: core::Scenario::from_json(text).map_err(err)? })
    }
    /// From a dict with the keys of the TOML format.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text: String = py
            .import("json")?
            .call_method1("dumps", (d,))
            .map_err(|e| PyValueError::new_err(format!("scenario: expected plain data (dicts, lists, numbers, strings): {e}")))?
            .extract()?;
        Self::from_json(&text)
    }
    fn to_json(&self) -> PyResult<String> {
        self.inner.to_json().map_err(err)
    }
    fn to_toml(&self) -> PyResult<String> {
        self.inner.to_toml().map_err(err)
    }
    /// Plain dict with every key, defaults filled in.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?.call_method1("loads", (self.to_json()?,))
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
    #[getter]
    fn goal_tolerance(&self) -> f64 {
        self.inner.goal_tolerance
    }
    /// Number of ticks a full run has.
    #[getter]
    fn n_ticks(&self) -> usize {
        (self.inner.duration / self.inner.dt).round() as usize + 1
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

/// Runs a scenario in Rust (no per-tick FFI); returns (dict of arrays, metrics JSON text).
#[pyfunction]
#[pyo3(signature = (scenario, method=None, seed=None))]
fn simulate<'py>(py: Python<'py>, scenario: &PyScenario, method: Option<&str>, seed: Option<u64>) -> PyResult<(Bound<'py, PyDict>, String)> {
    let m = method.map(Method::parse).transpose().map_err(err)?;
    let sc = scenario.inner.clone();
    let r = py.detach(move || core::simulate(&sc, m, seed)).map_err(err)?;
    let t = r.t.len();
    let n = r.n_segments;
    let k = r.n_spheres;
    let d = PyDict::new(py);
    d.set_item("t", out(py, r.t, &[t])?)?;
    d.set_item("q_true", out(py, r.q_true, &[t, 3 * n])?)?;
    d.set_item("q_est", out(py, r.q_est, &[t, 3 * n])?)?;
    d.set_item("commands", out(py, r.commands, &[t, 3 * n])?)?;
    d.set_item("measurements", out(py, r.measurements, &[t, n, 3])?)?;
    d.set_item("tips_true", out(py, r.tips_true, &[t, n, 3])?)?;
    d.set_item("tips_est", out(py, r.tips_est, &[t, n, 3])?)?;
    d.set_item("goals", out(py, r.goals, &[t, 3])?)?;
    d.set_item("spheres", out(py, r.spheres, &[t, k, 4])?)?;
    d.set_item("clearance", out(py, r.clearance, &[t])?)?;
    d.set_item("tip_error", out(py, r.tip_error, &[t])?)?;
    d.set_item("ready", numpy::PyArray1::from_vec(py, r.ready))?;
    d.set_item("active_segments", numpy::PyArray1::from_vec(py, r.active_segments))?;
    let metrics = serde_json::to_string(&r.metrics).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    Ok((d, metrics))
}

#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRobot>()?;
    m.add_class::<PyEkf>()?;
    m.add_class::<PySpheres>()?;
    m.add_class::<PyPointCloud>()?;
    m.add_class::<PyNavigator>()?;
    m.add_class::<PyScenario>()?;
    m.add_function(wrap_pyfunction!(magnetic_force, m)?)?;
    m.add_function(wrap_pyfunction!(electric_velocity, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
