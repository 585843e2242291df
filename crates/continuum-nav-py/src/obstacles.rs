//! `Spheres` and `PointCloud`: what the navigator is told of the obstacles in one tick.

use continuum_nav_core as core;
use nalgebra::Vector3;
use numpy::PyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::convert::{arr, bad_shape, err, opt_real, out, Real};

/// Spherical obstacles: (K, 4) rows x, y, z, r \[m\], optionally with (K, 3) centre velocities
/// \[m/s\] and (K,) bounds on their error along any direction \[m/s\] (used by the safety
/// filter, which takes the worst case; zero when not given).
#[pyclass(name = "Spheres", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
pub struct PySpheres {
    data: Vec<f64>,
    vel: Vec<f64>,
    unc: Vec<f64>,
}

#[pymethods]
impl PySpheres {
    #[new]
    #[pyo3(signature = (spheres, velocities=None, speed_uncertainty=None))]
    fn new(spheres: &Bound<'_, PyAny>, velocities: Option<&Bound<'_, PyAny>>, speed_uncertainty: Option<&Bound<'_, PyAny>>) -> PyResult<Self> {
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
        let unc = match speed_uncertainty {
            None => vec![0.0; k],
            Some(u) => {
                let u = arr(u, "speed_uncertainty")?;
                if !(u.shape == [k] || (k == 1 && u.shape.is_empty())) {
                    return Err(bad_shape("speed_uncertainty", &format!("({k},)"), &u.shape));
                }
                if u.data.iter().any(|x| !(x.is_finite() && *x >= 0.0)) {
                    return Err(PyValueError::new_err("speed_uncertainty: expected non-negative finite speeds [m/s]"));
                }
                u.data
            }
        };
        Ok(PySpheres { data, vel, unc })
    }
    /// (K,) bounds on the velocities' error \[m/s\].
    #[getter]
    fn speed_uncertainty<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.unc.clone(), &[self.unc.len()])
    }
    /// (K, 3) centre velocities \[m/s\].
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

/// Obstacle points, e.g. sampled surfaces: (M, 3) \[m\], indexed (k-d tree) once on
/// construction so that every navigator tick queries it in O(log M); `voxel_size` \[m\] keeps
/// one point per occupied voxel (its centre), which moves the cloud's surface by at most
/// `clearance_error` = sqrt(3) voxel_size / 2 (the safety filter widens its margin by it).
#[pyclass(name = "PointCloud", module = "continuum_nav._core", frozen)]
#[derive(Clone)]
pub struct PyPointCloud {
    pub(crate) cloud: core::obstacles::PointCloud,
}

impl PyPointCloud {
    pub(crate) fn from_core(cloud: core::obstacles::PointCloud) -> Self {
        PyPointCloud { cloud }
    }
}

#[pymethods]
impl PyPointCloud {
    #[new]
    #[pyo3(signature = (points, voxel_size=None))]
    fn new(py: Python<'_>, points: &Bound<'_, PyAny>, voxel_size: Option<Real>) -> PyResult<Self> {
        let voxel_size = opt_real(voxel_size, "voxel_size")?;
        let a = arr(points, "points")?;
        let data = match a.shape.as_slice() {
            [_, 3] => a.data,
            [0] => Vec::new(),
            s => return Err(bad_shape("points", "(M, 3)", s)),
        };
        // The index build of a large frame runs without the GIL (ROS callbacks, the viewer).
        let cloud = py.detach(|| core::obstacles::PointCloud::from_rows(&data, voxel_size)).map_err(err)?;
        Ok(PyPointCloud { cloud })
    }
    /// (M, 3) array (after down-sampling).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let data: Vec<f64> = self.cloud.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        out(py, data, &[self.cloud.len(), 3])
    }
    /// Bound \[m\] on how much closer the sensed surface may be than the kept points (0 unless
    /// down-sampled).
    #[getter]
    fn clearance_error(&self) -> f64 {
        self.cloud.distance_error()
    }
    /// How much closer than the nearest kept point the sampled surface may be at each of `at`
    /// (M, 3) points \[m\] ((M,) array): a third of the local spacing times sqrt(3) plus
    /// `clearance_error`, the bound the navigator keeps beside its margin.
    fn unseen_surface<'py>(&self, py: Python<'py>, at: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let a = arr(at, "at")?;
        let data = match a.shape.as_slice() {
            [_, 3] => a.data,
            [0] => Vec::new(),
            s => return Err(bad_shape("at", "(M, 3)", s)),
        };
        if data.iter().any(|v| !v.is_finite()) {
            return Err(PyValueError::new_err("at: expected finite coordinates [m]"));
        }
        let bound: Vec<f64> = data.chunks(3).map(|p| self.cloud.unseen_surface(&Vector3::new(p[0], p[1], p[2]))).collect();
        let m = bound.len();
        out(py, bound, &[m])
    }
    /// (M, 3) velocity of each point \[m/s\] and (M,) the bound on its error \[m/s\], or None
    /// for a cloud without motion (see `SphereTracker.track_cloud`).
    #[getter]
    #[allow(clippy::type_complexity)]
    fn motion<'py>(&self, py: Python<'py>) -> PyResult<Option<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)>> {
        let m = self.cloud.motion();
        if m.is_empty() {
            return Ok(None);
        }
        let v: Vec<f64> = m.iter().flat_map(|m| [m.velocity.x, m.velocity.y, m.velocity.z]).collect();
        let u: Vec<f64> = m.iter().map(|m| m.uncertainty).collect();
        Ok(Some((out(py, v, &[m.len(), 3])?, out(py, u, &[m.len()])?)))
    }
    fn __len__(&self) -> usize {
        self.cloud.len()
    }
    fn __repr__(&self) -> String {
        format!("PointCloud(<{} points>)", self.cloud.len())
    }
}

/// Collects Spheres / PointCloud / a list of them / None into core obstacles.
pub fn obstacles(obj: Option<&Bound<'_, PyAny>>) -> PyResult<core::Obstacles> {
    let mut spheres = Vec::new();
    let mut clouds = Vec::new();
    let mut vel = Vec::new();
    let mut unc = Vec::new();
    type Clouds = Vec<core::obstacles::PointCloud>;
    fn add(o: &Bound<'_, PyAny>, s: &mut Vec<f64>, p: &mut Clouds, v: &mut (Vec<f64>, Vec<f64>)) -> PyResult<()> {
        if let Ok(x) = o.extract::<PyRef<'_, PySpheres>>() {
            s.extend(&x.data);
            v.0.extend(&x.vel);
            v.1.extend(&x.unc);
        } else if let Ok(x) = o.extract::<PyRef<'_, PyPointCloud>>() {
            p.push(x.cloud.clone());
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
        let mut motion = (Vec::new(), Vec::new());
        add(o, &mut spheres, &mut clouds, &mut motion)?;
        (vel, unc) = motion;
    }
    let mut obs = core::Obstacles::from_rows(&spheres, &[]).map_err(err)?;
    // One cloud keeps its index (built once per frame); several are merged and indexed anew.
    obs.points = match clouds.len() {
        0 => core::obstacles::PointCloud::default(),
        1 => clouds.swap_remove(0),
        _ => {
            let error = clouds.iter().map(|c| c.distance_error()).fold(0.0, f64::max);
            core::obstacles::PointCloud::with_error(clouds.iter().flat_map(|c| c.iter().copied()).collect(), error)
        }
    };
    for ((s, v), u) in obs.spheres.iter_mut().zip(vel.chunks_exact(3)).zip(&unc) {
        s.velocity = Vector3::new(v[0], v[1], v[2]);
        s.speed_uncertainty = *u;
    }
    Ok(obs)
}
