//! `Robot`: constant-curvature kinematics of N segments, batched over sigmas and states.

use continuum_nav_core as core;
use core::kinematics::Config;
use numpy::PyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

/// Most backbone samples per segment (bounds the allocation).
pub const MAX_POINTS_PER_SEGMENT: usize = 10_000;

/// `points_per_segment` in [1, MAX_POINTS_PER_SEGMENT].
pub fn check_points_per_segment(points_per_segment: Int) -> PyResult<usize> {
    points_per_segment.count("points_per_segment", 1, MAX_POINTS_PER_SEGMENT)
}

use crate::convert::{arr, bad_shape, err, opt_real, out, sigmas, single_state, states, Int, Real};

/// A multi-segment tendon-driven continuum robot (constant-curvature kinematics).
#[pyclass(name = "Robot", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
pub struct PyRobot {
    pub inner: core::Robot,
}

fn segment_from_dict(d: &Bound<'_, PyAny>, i: usize) -> PyResult<core::Segment> {
    let d = d.cast::<PyDict>().map_err(|_| PyTypeError::new_err(format!("segments[{i}]: expected a dict of segment parameters")))?;
    let get = |k: &str| -> PyResult<Option<f64>> {
        match d.get_item(k)? {
            Some(v) => Ok(Some(v.extract::<Real>()?.get(&format!("segments[{i}].{k}"))?)),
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
    /// and optionally tendon_min, tendon_max \[m\], rate_max \[m/s\].
    #[new]
    fn new(segments: &Bound<'_, PyAny>) -> PyResult<Self> {
        let list = segments.try_iter().map_err(|_| PyTypeError::new_err("segments: expected a list of dicts"))?;
        let mut segs = Vec::new();
        for (i, s) in list.enumerate() {
            // Stop reading at the bound (the list may be endless); Robot::new names it.
            if i > core::kinematics::MAX_SEGMENTS {
                break;
            }
            segs.push(segment_from_dict(&s?, i)?);
        }
        Ok(PyRobot { inner: core::Robot::new(segs).map_err(err)? })
    }

    /// N identical segments (1 <= N <= 100). Limits default to +-15 % of length and 20 % of
    /// length per second. Bounds: length in [1e-4, 100] m, tendon_offset in [1e-6, 100] m, radius
    /// in [0, 100] m, -length < tendon_min <= 0 <= tendon_max <= length, 0 < rate_max <= 1000
    /// lengths/s. Bad values are a ValueError naming the argument; a bool or a non-number a
    /// TypeError.
    #[staticmethod]
    #[pyo3(signature = (segments=Int::new(3), length=Real::new(0.1), tendon_offset=Real::new(0.01), radius=Real::new(0.012), tendon_min=None, tendon_max=None, rate_max=None))]
    #[pyo3(text_signature = "(segments=3, length=0.1, tendon_offset=0.01, radius=0.012, tendon_min=None, tendon_max=None, rate_max=None)")]
    fn uniform(
        segments: Int,
        length: Real,
        tendon_offset: Real,
        radius: Real,
        tendon_min: Option<Real>,
        tendon_max: Option<Real>,
        rate_max: Option<Real>,
    ) -> PyResult<Self> {
        // Checked before the segments are allocated.
        let n = segments.count("segments", 1, core::kinematics::MAX_SEGMENTS)?;
        let mut s = core::Segment::new(length.get("length")?, tendon_offset.get("tendon_offset")?, radius.get("radius")?);
        s.tendon_min = opt_real(tendon_min, "tendon_min")?.unwrap_or(s.tendon_min);
        s.tendon_max = opt_real(tendon_max, "tendon_max")?.unwrap_or(s.tendon_max);
        s.rate_max = opt_real(rate_max, "rate_max")?.unwrap_or(s.rate_max);
        Ok(PyRobot { inner: core::Robot::new(vec![s; n]).map_err(err)? })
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
    /// (N,) nominal segment lengths \[m\].
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.segments().iter().map(|s| s.length).collect();
        let n = v.len();
        out(py, v, &[n])
    }
    /// (N,) body radii \[m\].
    #[getter]
    fn radii<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> = self.inner.segments().iter().map(|s| s.radius).collect();
        let n = v.len();
        out(py, v, &[n])
    }
    /// (3N, 2) tendon deviation limits, rows (min, max) \[m\].
    #[getter]
    fn tendon_limits<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let v: Vec<f64> =
            self.inner.segments().iter().flat_map(|s| [s.tendon_min, s.tendon_max, s.tendon_min, s.tendon_max, s.tendon_min, s.tendon_max]).collect();
        out(py, v, &[self.inner.n_tendons(), 2])
    }
    /// (3N,) tendon rate limits \[m/s\].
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
        let data: Vec<f64> = sg.iter().flat_map(|&s| self.inner.position_at(&f, s).iter().copied().collect::<Vec<_>>()).collect();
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
    #[allow(clippy::type_complexity)]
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

    /// Tip position of every segment: (N, 3) for q (3N,), (T, N, 3) for q (T, 3N). Every state
    /// method takes tendon deviations within (-length, length] of their segment (the model's
    /// domain; ValueError outside it).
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
    #[pyo3(signature = (points_per_segment=Int::new(10)), text_signature = "($self, points_per_segment=10)")]
    fn backbone_sigmas<'py>(&self, py: Python<'py>, points_per_segment: Int) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let points_per_segment = check_points_per_segment(points_per_segment)?;
        let s = self.inner.backbone_sigmas(points_per_segment);
        let m = s.len();
        out(py, s, &[m])
    }

    /// Backbone points: (M, 3) for q (3N,), (T, M, 3) for q (T, 3N), M = N*pps + 1.
    #[pyo3(signature = (q, points_per_segment=Int::new(10)), text_signature = "($self, q, points_per_segment=10)")]
    fn backbone<'py>(&self, py: Python<'py>, q: &Bound<'py, PyAny>, points_per_segment: Int) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let points_per_segment = check_points_per_segment(points_per_segment)?;
        let (qs, pre) = states(&self.inner, q, "q")?;
        let sg = self.inner.backbone_sigmas(points_per_segment);
        let mut data = Vec::with_capacity(qs.len() * sg.len() * 3);
        for q in &qs {
            let f = self.inner.frames(q, false);
            for &s in &sg {
                data.extend(self.inner.position_at(&f, s).iter());
            }
        }
        let mut shape = pre;
        shape.extend([sg.len(), 3]);
        out(py, data, &shape)
    }

    /// Arc lengths s_i (N,) for q (3N,), (T, N) for q (T, 3N) \[m\].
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
            format!("Robot.uniform(segments={}, length={}, tendon_offset={}, radius={})", s.len(), s[0].length, s[0].tendon_offset, s[0].radius)
        } else {
            format!("Robot(<{} segments>)", s.len())
        }
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.extract::<PyRef<'_, PyRobot>>().is_ok_and(|o| o.inner == self.inner)
    }
}
