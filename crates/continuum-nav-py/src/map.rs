//! `VoxelMap`: the core's camera map (`continuum_nav_core::map`) for depth images that come from
//! outside the simulator (a ROS camera, a recorded frame): each call fuses one frame per camera
//! with the robot's body and hands back the cloud the navigator takes.

use continuum_nav_core as core;
use core::map::{BodyBall, DepthFrame, MapConfig, Pinhole, VoxelMap};
use nalgebra::Vector3;
use numpy::PyArrayDyn;
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{arr, bad_shape, err, out, to_py, vec3};
use crate::obstacles::PyPointCloud;

/// The keys of one frame's dict.
const FRAME_KEYS: [&str; 9] = ["depth", "position", "orientation", "fx", "fy", "cx", "cy", "max_range", "grow"];

/// A sparse log-odds voxel map fused from depth frames (`[sensor.map]`'s settings as a dict;
/// `enabled` is the scenario's switch and means nothing here). See docs/point-clouds.md.
#[pyclass(name = "VoxelMap", module = "continuum_nav._core")]
pub struct PyVoxelMap {
    map: VoxelMap,
    /// Cameras of the first call (0 before it): the map follows clusters per camera by its index,
    /// so every call brings the same cameras in the same order. A camera's image size may change
    /// (a ROS camera's placeholder frame until its CameraInfo comes, a new resolution): clusters
    /// are followed in the world, not in the image.
    cameras: usize,
}

fn config_from(py: Python<'_>, config: Option<&Bound<'_, PyDict>>) -> PyResult<MapConfig> {
    let d = PyDict::new(py);
    if let Some(c) = config {
        d.update(c.as_mapping())?;
    }
    crate::convert::reject_complex(d.as_any(), "map")?;
    let mut de = pythonize::Depythonizer::from_object(d.as_any());
    let cfg = serde_path_to_error::deserialize::<_, MapConfig>(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let msg = e.inner().to_string().replace('`', "'");
        let text = if path.is_empty() || path == "." { format!("map: {msg}") } else { format!("map.{path}: {msg}") };
        if msg.starts_with("invalid type") {
            PyTypeError::new_err(text)
        } else {
            PyValueError::new_err(text)
        }
    })?;
    crate::convert::reject_coerced_bools(d.as_any(), &to_py(py, &cfg)?, "map")?;
    cfg.validate().map_err(|e| PyValueError::new_err(format!("map.{e}")))?;
    Ok(cfg)
}

fn real(d: &Bound<'_, PyDict>, key: &str, at: &str) -> PyResult<f64> {
    let v = d.get_item(key)?.ok_or_else(|| PyValueError::new_err(format!("{at}.{key}: missing (a frame needs {})", FRAME_KEYS[..8].join(", "))))?;
    if v.is_instance_of::<pyo3::types::PyBool>() {
        return Err(PyTypeError::new_err(format!("{at}.{key}: expected a real number, got a bool")));
    }
    v.extract::<f64>().map_err(|_| {
        PyTypeError::new_err(format!("{at}.{key}: expected a real number, got {}", v.get_type().name().map(|n| n.to_string()).unwrap_or_default()))
    })
}

/// One frame dict -> the core's frame (every error names `frames[i].key`).
fn frame_from(d: &Bound<'_, PyAny>, i: usize, body: &[BodyBall]) -> PyResult<DepthFrame> {
    let at = format!("frames[{i}]");
    let d = d.cast::<PyDict>().map_err(|_| PyTypeError::new_err(format!("{at}: expected a dict with keys {}", FRAME_KEYS.join(", "))))?;
    for k in d.keys() {
        let k: String = k.extract().map_err(|_| PyTypeError::new_err(format!("{at}: keys must be strings")))?;
        if !FRAME_KEYS.contains(&k.as_str()) {
            return Err(PyValueError::new_err(format!("{at}.{k}: unknown key; expected one of {}", FRAME_KEYS.join(", "))));
        }
    }
    let item = |k: &str| d.get_item(k)?.ok_or_else(|| PyValueError::new_err(format!("{at}.{k}: missing")));
    let depth = arr(&item("depth")?, &format!("{at}.depth"))?;
    let (h, w) = match depth.shape.as_slice() {
        [h, w] if *h > 0 && *w > 0 => (*h, *w),
        s => return Err(bad_shape(&format!("{at}.depth"), "(H, W) depths [m]", s)),
    };
    let origin = vec3(&item("position")?, &format!("{at}.position"))?;
    let q = arr(&item("orientation")?, &format!("{at}.orientation"))?;
    if q.shape != [4] {
        return Err(bad_shape(&format!("{at}.orientation"), "(4,) quaternion [w, x, y, z]", &q.shape));
    }
    let named = |e: core::Error| PyValueError::new_err(format!("{at}.{e}"));
    let cam = Pinhole::from_intrinsics(
        origin,
        [q.data[0], q.data[1], q.data[2], q.data[3]],
        real(d, "fx", &at)?,
        real(d, "fy", &at)?,
        real(d, "cx", &at)?,
        real(d, "cy", &at)?,
        w,
        h,
        real(d, "max_range", &at)?,
    )
    .map_err(named)?;
    let grow = match d.get_item("grow")? {
        Some(_) => real(d, "grow", &at)?,
        None => 0.0,
    };
    DepthFrame::from_depth(cam, &depth.data, body, grow).map_err(named)
}

#[pymethods]
impl PyVoxelMap {
    #[new]
    #[pyo3(signature = (config=None))]
    fn new(py: Python<'_>, config: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        Ok(PyVoxelMap { map: VoxelMap::new(config_from(py, config)?).map_err(err)?, cameras: 0 })
    }

    /// Fuses one frame per camera taken at time `t` \[s\] with the robot's `body`, (K, 4) balls
    /// x, y, z, r \[m\] along the backbone a few mm apart (the estimated body grown by its
    /// error), and returns what the integration did (counts). Each frame is a dict: `depth` (H,
    /// W) depths along the optical axis \[m\] (REP 118: NaN, 0, -inf no reading; +inf nothing),
    /// `position` (3,) \[m\] and `orientation` `[w, x, y, z]` of the optical frame (x right, y
    /// down, z forward) in the world, `fx`, `fy`, `cx`, `cy` \[px\] as in a CameraInfo's `K`,
    /// `max_range` \[m\], optional `grow` \[m\]: readings within that of the body are the robot's
    /// own. The same cameras come in the same order every call (a camera's image size may
    /// change).
    #[pyo3(signature = (frames, body, t))]
    fn integrate<'py>(&mut self, py: Python<'py>, frames: &Bound<'py, PyAny>, body: &Bound<'py, PyAny>, t: f64) -> PyResult<Bound<'py, PyDict>> {
        let b = arr(body, "body")?;
        let balls: Vec<BodyBall> = match b.shape.as_slice() {
            [_, 4] => b.data.chunks(4).map(|r| BodyBall { center: Vector3::new(r[0], r[1], r[2]), radius: r[3] }).collect(),
            s => return Err(bad_shape("body", "(K, 4) balls x, y, z, r", s)),
        };
        if balls.is_empty() || b.data.iter().any(|v| !v.is_finite()) || balls.iter().any(|s| s.radius < 0.0) {
            return Err(PyValueError::new_err("body: expected at least one ball with finite coordinates and a radius >= 0 [m]"));
        }
        let list = frames.cast::<PyList>().map_err(|_| PyTypeError::new_err("frames: expected a list of frame dicts (one per camera)"))?;
        if list.is_empty() {
            return Err(PyValueError::new_err("frames: expected at least one frame"));
        }
        if self.cameras != 0 && list.len() != self.cameras {
            return Err(PyValueError::new_err(format!("frames: expected {} (one frame per camera of the first call), got {}", self.cameras, list.len())));
        }
        let got = list.iter().enumerate().map(|(i, f)| frame_from(&f, i, &balls)).collect::<PyResult<Vec<_>>>()?;
        let map = &mut self.map;
        let stats = py.detach(|| map.integrate(&got, &balls, t)).map_err(err)?;
        self.cameras = got.len();
        let d = PyDict::new(py);
        for (k, v) in [
            ("hits", stats.hits),
            ("unknown_written", stats.unknown_written),
            ("carved", stats.carved),
            ("superseded", stats.superseded),
            ("decayed", stats.decayed),
            ("body_freed", stats.body_freed),
            ("exported", stats.exported),
            ("clusters", stats.clusters),
        ] {
            d.set_item(k, v)?;
        }
        Ok(d)
    }

    /// The obstacles of the last integration: occupied and unknown cell centres within `range`
    /// of the body, with their motion (what the navigator takes).
    #[getter]
    fn cloud(&self) -> PyPointCloud {
        PyPointCloud::from_core(self.map.cloud().clone())
    }

    /// The closest occupied or unknown point of the last cloud to `p` (3,) \[m\]: (distance \[m\],
    /// the point (3,)); (inf, zeros) when the cloud is empty.
    fn closest<'py>(&self, py: Python<'py>, p: &Bound<'py, PyAny>) -> PyResult<(f64, Bound<'py, PyArrayDyn<f64>>)> {
        let (d, q) = self.map.closest(&vec3(p, "p")?);
        Ok((d, out(py, vec![q.x, q.y, q.z], &[3])?))
    }

    /// (occupied, unknown) cells stored.
    #[getter]
    fn counts(&self) -> (usize, usize) {
        self.map.counts()
    }

    /// Bytes the cell table holds.
    #[getter]
    fn memory_bytes(&self) -> usize {
        self.map.memory_bytes()
    }

    /// The map's settings as a dict (the `[sensor.map]` keys).
    #[getter]
    fn config<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.map.config)
    }
}
