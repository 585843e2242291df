//! `Navigator` and the field functions of section 11.3.

use continuum_nav_core as core;
use core::{Method, NavigatorConfig};
use nalgebra::Vector3;
use numpy::PyArrayDyn;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{arr, bad_shape, err, out, to_py, vec3, Real};
use crate::robot::PyRobot;

/// The navigator's config from keyword arguments (the `[navigator]` keys); unknown keys and bad
/// values are named. Values are checked by `NavigatorConfig::validate` in `Navigator::new`.
pub(crate) fn config_from_kwargs(py: Python<'_>, method: Option<&str>, gains: Option<&Bound<'_, PyDict>>) -> PyResult<NavigatorConfig> {
    let d = PyDict::new(py);
    if let Some(g) = gains {
        d.update(g.as_mapping())?;
    }
    if d.contains("method")? {
        return Err(PyValueError::new_err("method: pass it as the method argument, not as a gain"));
    }
    if let Some(m) = method {
        d.set_item("method", m)?;
    }
    crate::convert::reject_complex(d.as_any(), "")?;
    let mut de = pythonize::Depythonizer::from_object(d.as_any());
    let config = serde_path_to_error::deserialize::<_, NavigatorConfig>(&mut de).map_err(|e| {
        let path = e.path().to_string();
        let msg = e.inner().to_string().replace('`', "'");
        let text = if path.is_empty() || path == "." { format!("navigator: {msg}") } else { format!("{path}: {msg}") };
        // A keyword of the wrong type (gain=True, gain="3") is a TypeError, as for the arguments.
        if msg.starts_with("invalid type") || msg.contains("is not an instance of") {
            pyo3::exceptions::PyTypeError::new_err(text)
        } else {
            PyValueError::new_err(text)
        }
    })?;
    crate::convert::reject_coerced_bools(d.as_any(), &to_py(py, &config)?, "")?;
    Ok(config)
}

/// `current` with `method` (default: its own) and the [navigator] keys of `gains` replaced,
/// validated (a running navigator's settings changed at run time).
pub(crate) fn config_updated(py: Python<'_>, current: &NavigatorConfig, method: Option<&str>, gains: Option<&Bound<'_, PyDict>>) -> PyResult<NavigatorConfig> {
    let d = to_py(py, current)?.cast_into::<PyDict>()?;
    let m = match method {
        Some(m) => m.to_string(),
        None => current.method.name().to_string(),
    };
    d.del_item("method")?;
    if let Some(g) = gains {
        d.update(g.as_mapping())?;
    }
    let config = config_from_kwargs(py, Some(&m), Some(&d))?;
    config.validate().map_err(err)?;
    Ok(config)
}

/// The reactive navigator: attraction at the tip plus electric or magnetic repulsion.
#[pyclass(name = "Navigator", module = "continuum_nav._core")]
pub struct PyNavigator {
    pub inner: core::Navigator,
}

#[pymethods]
impl PyNavigator {
    /// `gains` are the [navigator] keys of a scenario (gain, eta, rho0, c, rb, ...).
    #[new]
    /// `method`: "guarded" (the default, this project's navigator), or the chapter's "electric"
    /// or "magnetic", or "none" (attraction only).
    #[pyo3(signature = (robot, method=None, goal=None, dt=Real::new(0.01), **gains), text_signature = "(robot, method=None, goal=None, dt=0.01, **gains)")]
    fn new(
        py: Python<'_>,
        robot: &PyRobot,
        method: Option<&str>,
        goal: Option<&Bound<'_, PyAny>>,
        dt: Real,
        gains: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        let dt = dt.get("dt")?;
        if let Some(m) = method {
            Method::parse(m).map_err(err)?;
        }
        let spec = config_from_kwargs(py, method, gains)?;
        let goal = match goal {
            Some(g) => vec3(g, "goal")?,
            None => {
                let n = robot.inner.n_segments() as f64;
                robot.inner.pose(&vec![0.0; robot.inner.n_tendons()], n).map_err(err)?.p
            }
        };
        Ok(PyNavigator { inner: core::Navigator::new(robot.inner.clone(), spec, goal, dt).map_err(err)? })
    }

    /// Goal of the tip (3,) \[m\].
    #[getter]
    fn goal<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.inner.goal.iter().copied().collect(), &[3])
    }
    #[setter]
    fn set_goal(&mut self, g: &Bound<'_, PyAny>) -> PyResult<()> {
        let v = self.inner.goal_velocity;
        self.inner.set_goal(vec3(g, "goal")?, v).map_err(err)
    }
    /// Velocity of the goal (3,) \[m/s\], fed forward when `feedforward` is on.
    #[getter]
    fn goal_velocity<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        out(py, self.inner.goal_velocity.iter().copied().collect(), &[3])
    }
    #[setter]
    fn set_goal_velocity(&mut self, g: &Bound<'_, PyAny>) -> PyResult<()> {
        let p = self.inner.goal;
        self.inner.set_goal(p, vec3(g, "goal_velocity")?).map_err(err)
    }
    #[getter]
    fn method(&self) -> &'static str {
        self.inner.config().method.name()
    }
    /// The navigator's settings as a dict (the [navigator] keys).
    #[getter]
    fn gains<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.config())
    }
    /// Body coordinates of the points subjected to potentials.
    #[getter]
    fn psp_sigmas<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let s = self.inner.psp_sigmas().to_vec();
        let n = s.len();
        out(py, s, &[n])
    }

    /// Tendon rates (3N,) \[m/s\] for the state q among obstacles (Spheres, PointCloud, a list, None).
    #[pyo3(signature = (q, obstacles=None))]
    fn command<'py>(&mut self, py: Python<'py>, q: &Bound<'py, PyAny>, obstacles: Option<&Bound<'py, PyAny>>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        Ok(self.command_info(py, q, obstacles)?.0)
    }

    /// Like `command`, plus a dict: mode ("navigate"; safe mode: "hold" or "retreat"), v_goal,
    /// v_obs (3,), contact (sigma, body, surface, clearance) or None, filtered (the safety filter
    /// acted), infeasible, barriers, escaping, margin \[m\] (the rows' margin this tick).
    #[pyo3(signature = (q, obstacles=None))]
    fn command_info<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyDict>)> {
        self.tick(py, q, obstacles, false)
    }

    /// Safe mode (docs/safety.md "Safe mode"), for a tick on which the estimate is not trusted:
    /// `q` the dead-reckoned state (the last trusted estimate integrated with the commands
    /// since). Zero rates while nothing is near ("hold"); else the body backs away through the
    /// safety filter, tip task off ("retreat"). Returns (rates (3N,), info) as `command_info`.
    #[pyo3(signature = (q, obstacles=None))]
    fn safe_command_info<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyDict>)> {
        self.tick(py, q, obstacles, true)
    }

    /// The tendons held fixed (3N flags; all false: none): the navigator plans without their
    /// columns and commands them exactly 0 (the supervisor sets them from the estimator's stuck
    /// tendons).
    #[getter]
    fn frozen(&self) -> Vec<bool> {
        let f = self.inner.frozen();
        if f.is_empty() {
            vec![false; self.inner.robot().n_tendons()]
        } else {
            f.to_vec()
        }
    }

    /// Holds the `frozen` tendons (a sequence of 3N booleans, or empty: none) fixed from the next
    /// command on: their columns leave every Jacobian the command is planned with (tip task,
    /// avoidance, retreat, escape plans), their rates are 0.
    fn set_frozen(&mut self, frozen: &Bound<'_, PyAny>) -> PyResult<()> {
        let n3 = self.inner.robot().n_tendons();
        let bad = || PyValueError::new_err(format!("frozen: expected a sequence of {n3} booleans (one per tendon) or none"));
        if frozen.is_instance_of::<pyo3::types::PyString>() {
            return Err(bad());
        }
        let flags: Vec<bool> = frozen.extract().map_err(|_| bad())?;
        self.inner.set_frozen(&flags).map_err(err)
    }

    fn __repr__(&self) -> String {
        let g = self.inner.goal;
        format!("Navigator(method={:?}, goal=({}, {}, {}))", self.inner.config().method.name(), g[0], g[1], g[2])
    }
}

impl PyNavigator {
    /// One command (`safe`: the safe mode's) on state `q` (3N,) with the sensed obstacles.
    fn tick<'py>(
        &mut self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: Option<&Bound<'py, PyAny>>,
        safe: bool,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyDict>)> {
        let n3 = self.inner.robot().n_tendons();
        let a = arr(q, "q")?;
        if a.shape != [n3] {
            return Err(bad_shape("q", &format!("({n3},)"), &a.shape));
        }
        let obs = crate::obstacles::obstacles(obstacles)?;
        let mut u = vec![0.0; n3];
        let info = if safe { self.inner.safe_command(&a.data, &obs, &mut u) } else { self.inner.command(&a.data, &obs, &mut u) }.map_err(err)?;
        Ok((out(py, u, &[n3])?, info_dict(py, &info)?))
    }
}

/// The command info as a dict (see `Navigator.command_info`).
pub(crate) fn info_dict<'py>(py: Python<'py>, info: &core::CommandInfo) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("mode", info.mode.name())?;
    d.set_item("v_goal", out(py, info.v_goal.iter().copied().collect(), &[3])?)?;
    d.set_item("v_obs", out(py, info.v_obs.iter().copied().collect(), &[3])?)?;
    d.set_item("filtered", info.filtered)?;
    d.set_item("infeasible", info.infeasible)?;
    d.set_item("barriers", info.barriers)?;
    d.set_item("escaping", info.escaping)?;
    d.set_item("margin", info.margin)?;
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
    Ok(d)
}

/// The magnetic force of eq. 11.18 with shadow current l_o = -l_a (eq. 11.20) and the
/// 90-degree special case; r_o: obstacle relative to the robot point (3,), l_a: unit tangent.
#[pyfunction]
#[pyo3(signature = (r_o, l_a, c=Real::new(1.0), rb=Real::new(0.04), collinear_tol=Real::new(0.02), prefer=None))]
#[pyo3(text_signature = "(r_o, l_a, c=1.0, rb=0.04, collinear_tol=0.02, prefer=None)")]
pub fn magnetic_force<'py>(
    py: Python<'py>,
    r_o: &Bound<'py, PyAny>,
    l_a: &Bound<'py, PyAny>,
    c: Real,
    rb: Real,
    collinear_tol: Real,
    prefer: Option<&Bound<'py, PyAny>>,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (c, rb, collinear_tol) = (c.get("c")?, rb.get("rb")?, collinear_tol.get("collinear_tol")?);
    core::fields::check_magnetic(c, rb, collinear_tol).map_err(err)?;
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
#[pyo3(signature = (rho, away, eta=Real::new(1.0), rho0=Real::new(0.04), max_speed=Real::new(f64::INFINITY)))]
#[pyo3(text_signature = "(rho, away, eta=1.0, rho0=0.04, max_speed=...)")]
pub fn electric_velocity<'py>(
    py: Python<'py>,
    rho: Real,
    away: &Bound<'py, PyAny>,
    eta: Real,
    rho0: Real,
    max_speed: Real,
) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    let (rho, eta, rho0, max_speed) = (rho.get("rho")?, eta.get("eta")?, rho0.get("rho0")?, max_speed.get("max_speed")?);
    core::fields::check_electric(rho, eta, rho0, max_speed).map_err(err)?;
    let a = vec3(away, "away")?;
    let n = a.norm();
    if (n - 1.0).abs() > 1e-6 {
        return Err(PyValueError::new_err(format!("away: expected a unit vector, got norm {n}")));
    }
    let v = core::fields::electric(rho, &a, eta, rho0, max_speed);
    out(py, v.iter().copied().collect(), &[3])
}

/// One control tick with its fallback (see `continuum_nav_core::navigation::supervisor`): the
/// navigator's command while the estimator trusts its estimate, else safe mode on the
/// dead-reckoned state. The loop of `simulate` and of the ROS 2 navigator node.
#[pyclass(name = "Supervisor", module = "continuum_nav._core")]
pub struct PySupervisor {
    inner: core::Supervisor,
}

#[pymethods]
impl PySupervisor {
    /// `q0` (3N,) \[m\]: where dead reckoning starts (the estimator's initial state); `dt` \[s\]:
    /// the control period.
    #[new]
    fn new(q0: &Bound<'_, PyAny>, dt: Real) -> PyResult<Self> {
        let a = arr(q0, "q0")?;
        if a.shape.len() != 1 {
            return Err(bad_shape("q0", "(3N,)", &a.shape));
        }
        Ok(PySupervisor { inner: core::Supervisor::new(&a.data, dt.get("dt")?).map_err(err)? })
    }

    /// The dead-reckoned tendon state (3N,) \[m\] (the estimate while it is trusted).
    #[getter]
    fn dead_reckoned<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
        let q = self.inner.dead_reckoned().to_vec();
        let n = q.len();
        out(py, q, &[n])
    }

    /// This tick's command after `ekf.step(...)`: (rates (3N,) \[m/s\], info) as
    /// `Navigator.command_info`, whose "mode" says navigate, hold or retreat.
    #[pyo3(signature = (ekf, navigator, obstacles=None))]
    fn command<'py>(
        &mut self,
        py: Python<'py>,
        ekf: PyRef<'py, crate::estimation::PyEkf>,
        mut navigator: PyRefMut<'py, PyNavigator>,
        obstacles: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<(Bound<'py, PyArrayDyn<f64>>, Bound<'py, PyDict>)> {
        let n3 = navigator.inner.robot().n_tendons();
        let obs = crate::obstacles::obstacles(obstacles)?;
        let mut u = vec![0.0; n3];
        let info = self.inner.command(&ekf.inner, &mut navigator.inner, &obs, &mut u).map_err(err)?;
        Ok((out(py, u, &[n3])?, info_dict(py, &info)?))
    }

    fn __repr__(&self) -> String {
        format!("Supervisor(tendons={})", self.inner.dead_reckoned().len())
    }
}
