//! `SphereTracker`: the core's obstacle memory (velocity estimates, persistence of spheres no
//! longer seen, growing margins).

use continuum_nav_core as core;
use core::{Obstacles, TrackerConfig};
use numpy::PyArrayDyn;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{arr, bad_shape, err, opt_real, out, Int, Real};
use crate::obstacles::PyPointCloud;

/// Velocity estimates and memory of sensed spheres (see `continuum_nav_core::tracking`).
#[pyclass(name = "SphereTracker", module = "continuum_nav._core")]
pub struct PySphereTracker {
    inner: core::SphereTracker,
}

#[pymethods]
impl PySphereTracker {
    /// `memory` \[s\]: how long an unseen sphere is kept; `margin_rate` \[m/s\]: its radius growth
    /// per second since last seen; `smoothing`: weight of the previous velocity;
    /// `position_smoothing`: weight of the predicted centre against the sensed one;
    /// `noise_sigmas`: radius inflation and velocity shrinkage in standard deviations of the
    /// estimated detection noise; `noise_floor` \[m\]: scatter left to the motion model;
    /// `noise_window`: updates in the running mean square of the innovations; `speed_bound`
    /// \[m/s\]: the bound on every obstacle's speed (the uncertainty of a velocity not yet
    /// estimated); `velocity_window`: updates in a noisy track's least-squares velocity;
    /// `cloud_link` \[m\]: neighbour distance that joins cloud points into one object.
    #[new]
    #[pyo3(signature = (memory=None, margin_rate=None, smoothing=None, position_smoothing=None, noise_sigmas=None, noise_floor=None, noise_window=None,
                        speed_bound=None, velocity_window=None, cloud_link=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        memory: Option<Real>,
        margin_rate: Option<Real>,
        smoothing: Option<Real>,
        position_smoothing: Option<Real>,
        noise_sigmas: Option<Real>,
        noise_floor: Option<Real>,
        noise_window: Option<Int>,
        speed_bound: Option<Real>,
        velocity_window: Option<Int>,
        cloud_link: Option<Real>,
    ) -> PyResult<Self> {
        let d = TrackerConfig::default();
        let cfg = TrackerConfig {
            memory: opt_real(memory, "memory")?.unwrap_or(d.memory),
            margin_rate: opt_real(margin_rate, "margin_rate")?.unwrap_or(d.margin_rate),
            smoothing: opt_real(smoothing, "smoothing")?.unwrap_or(d.smoothing),
            position_smoothing: opt_real(position_smoothing, "position_smoothing")?.unwrap_or(d.position_smoothing),
            noise_sigmas: opt_real(noise_sigmas, "noise_sigmas")?.unwrap_or(d.noise_sigmas),
            noise_floor: opt_real(noise_floor, "noise_floor")?.unwrap_or(d.noise_floor),
            // the range is checked by TrackerConfig::validate; this only bounds the cast
            noise_window: match noise_window {
                Some(w) => w.count("noise_window", 0, u32::MAX as usize)? as u32,
                None => d.noise_window,
            },
            speed_bound: opt_real(speed_bound, "speed_bound")?.unwrap_or(d.speed_bound),
            velocity_window: match velocity_window {
                Some(w) => w.count("velocity_window", 0, u32::MAX as usize)? as u32,
                None => d.velocity_window,
            },
            cloud_link: opt_real(cloud_link, "cloud_link")?.unwrap_or(d.cloud_link),
        };
        Ok(PySphereTracker { inner: core::SphereTracker::new(cfg).map_err(err)? })
    }

    /// One update `dt` \[s\] after the previous one with the sensed spheres (K, 4) rows x, y, z, r
    /// \[m\] and optionally one integer identity per sphere (matched by identity, else by nearest
    /// centre). Returns (spheres (M, 4), velocities (M, 3) \[m/s\], ages (M,) \[s\]): the K seen
    /// ones first, then the remembered ones (extrapolated, inflated, age > 0).
    #[pyo3(signature = (spheres, dt, keys=None))]
    #[allow(clippy::type_complexity)]
    fn update<'py>(
        &mut self,
        py: Python<'py>,
        spheres: &Bound<'py, PyAny>,
        dt: Real,
        keys: Option<Vec<Int>>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyArrayDyn<f64>>)> {
        let a = arr(spheres, "spheres")?;
        let rows = match a.shape.as_slice() {
            [_, 4] | [0] => a.data,
            s => return Err(bad_shape("spheres", "(K, 4) rows x, y, z, r", s)),
        };
        let mut seen = Obstacles::from_rows(&rows, &[]).map_err(err)?;
        let dt = dt.get("dt")?;
        let keys = keys.map(|k| k.iter().enumerate().map(|(i, v)| v.seed(&format!("keys[{i}]"))).collect::<PyResult<Vec<u64>>>()).transpose()?;
        self.inner.update_spheres(&mut seen, dt, keys.as_deref()).map_err(err)?;
        let m = seen.spheres.len();
        let s: Vec<f64> = seen.spheres.iter().flat_map(|s| [s.center.x, s.center.y, s.center.z, s.radius]).collect();
        let v: Vec<f64> = seen.spheres.iter().flat_map(|s| [s.velocity.x, s.velocity.y, s.velocity.z]).collect();
        let ages: Vec<f64> = self.inner.tracks().iter().map(|t| t.age).collect();
        Ok((out(py, s, &[m, 4])?, out(py, v, &[m, 3])?, out(py, ages, &[m])?))
    }

    /// Bound on the error of each reported velocity along any direction after the last update
    /// (M,) \[m/s\] (pass it on as `Spheres(..., speed_uncertainty=...)`).
    #[getter]
    fn speed_uncertainty<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n: Vec<f64> = self.inner.tracks().iter().map(|t| t.speed_uncertainty).collect();
        let m = n.len();
        out(py, n, &[m])
    }

    /// The point cloud `cloud` sensed `dt` \[s\] after the previous one, returned with the
    /// motion of its points (velocity and its uncertainty per cluster, from successive clouds;
    /// unknown ones at the speed bound). A cloud already carrying motion passes unchanged.
    fn track_cloud(&mut self, cloud: &PyPointCloud, dt: Real) -> PyResult<PyPointCloud> {
        let dt = dt.get("dt")?;
        Ok(PyPointCloud::from_core(self.inner.update_cloud(&cloud.cloud, dt).map_err(err)?))
    }

    /// Forgets every track.
    fn clear(&mut self) {
        self.inner.clear();
    }

    /// Estimated detection noise sigma_n of each track after the last update (M,) \[m\].
    #[getter]
    fn noise<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let n: Vec<f64> = self.inner.tracks().iter().map(|t| t.noise).collect();
        let m = n.len();
        out(py, n, &[m])
    }

    /// Number of tracks (seen and remembered) after the last update.
    fn __len__(&self) -> usize {
        self.inner.tracks().len()
    }

    /// The settings: memory, margin_rate, smoothing, position_smoothing, noise_sigmas,
    /// noise_floor, noise_window, speed_bound, velocity_window, cloud_link.
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        let c = self.inner.config();
        d.set_item("memory", c.memory)?;
        d.set_item("margin_rate", c.margin_rate)?;
        d.set_item("smoothing", c.smoothing)?;
        d.set_item("position_smoothing", c.position_smoothing)?;
        d.set_item("noise_sigmas", c.noise_sigmas)?;
        d.set_item("noise_floor", c.noise_floor)?;
        d.set_item("noise_window", c.noise_window)?;
        d.set_item("speed_bound", c.speed_bound)?;
        d.set_item("velocity_window", c.velocity_window)?;
        d.set_item("cloud_link", c.cloud_link)?;
        Ok(d)
    }

    fn __repr__(&self) -> String {
        let c = self.inner.config();
        format!("SphereTracker(memory={}, margin_rate={}, smoothing={}, tracks={})", c.memory, c.margin_rate, c.smoothing, self.inner.tracks().len())
    }
}
