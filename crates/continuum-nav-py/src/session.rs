//! `Session`: the closed loop stepped from Python, on the Rust constant-curvature plant or on a
//! plant written in Python (the PyElastica rod); the one place where a tick crosses the FFI, and
//! only for a Python plant.

use std::sync::{Arc, Mutex};

use continuum_nav_core as core;
use continuum_nav_sim::sensor::SensorSpec;
use continuum_nav_sim::{Plant, RunOptions, SampledBody, Session, TrueBody};
use nalgebra::Vector3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::convert::{arr, bad_shape, err, out, to_py, vec3, Int};
use crate::robot::PyRobot;
use crate::scenario::PyScenario;
use crate::sim::{build_result, PySimResult};

/// Per-tick series of a chunk: t, clearance, tip error (T each), commands (T * 3N).
type Series = (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>);

/// The error a Python plant raised, kept to be raised again as itself.
type Raised = Arc<Mutex<Option<PyErr>>>;

/// A plant implemented in Python: `q()` (3N,), `backbone(sigmas)` (M, 3), `tips()` (N, 3),
/// `advance(u, dt)`, and optionally `metrics()` (a dict of numbers) and `name` (a string).
struct PyPlant {
    obj: Py<PyAny>,
    name: String,
    q: Vec<f64>,
    sigmas: Vec<f64>,
    raised: Raised,
}

impl PyPlant {
    /// Runs `f` with the GIL; a Python exception is kept and surfaces as a core error.
    fn call<T>(&self, what: &str, f: impl FnOnce(Python<'_>, &Bound<'_, PyAny>) -> PyResult<T>) -> core::Result<T> {
        Python::attach(|py| {
            f(py, self.obj.bind(py)).map_err(|e| {
                let text = e.value(py).to_string();
                if let Ok(mut slot) = self.raised.lock() {
                    slot.get_or_insert(e);
                }
                core::Error::InvalidArgument { name: format!("plant.{what}"), expected: "a plant that answers".into(), got: text }
            })
        })
    }

    fn read_q(&mut self, robot: &core::Robot) -> core::Result<()> {
        let n3 = robot.n_tendons();
        let q = self.call("q", |_, o| {
            let a = arr(&o.call_method0("q")?, "plant.q()")?;
            if a.data.len() != n3 || a.shape.len() != 1 {
                return Err(bad_shape("plant.q()", &format!("({n3},) tendon deviations [m]"), &a.shape));
            }
            Ok(a.data)
        })?;
        robot.check_q("plant.q()", &q)?;
        self.q = q;
        Ok(())
    }
}

fn rows3(a: crate::convert::Arr, name: &str, m: usize) -> PyResult<Vec<Vector3<f64>>> {
    if a.shape != [m, 3] {
        return Err(bad_shape(name, &format!("({m}, 3) points [m]"), &a.shape));
    }
    Ok(a.data.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect())
}

impl Plant for PyPlant {
    fn name(&self) -> &str {
        &self.name
    }

    fn q(&self) -> &[f64] {
        &self.q
    }

    fn body(&mut self, robot: &core::Robot) -> core::Result<TrueBody> {
        self.read_q(robot)?;
        let (m, n) = (self.sigmas.len(), robot.n_segments());
        let sigmas = self.sigmas.clone();
        let (points, tips) = self.call("backbone", |py, o| {
            let s = out(py, sigmas.clone(), &[m])?;
            let points = rows3(arr(&o.call_method1("backbone", (s,))?, "plant.backbone()")?, "plant.backbone()", m)?;
            let tips = rows3(arr(&o.call_method0("tips")?, "plant.tips()")?, "plant.tips()", n)?;
            Ok((points, tips))
        })?;
        Ok(TrueBody::Sampled(SampledBody::new(robot, sigmas, points, tips)?))
    }

    fn advance(&mut self, robot: &core::Robot, u: &[f64], dt: f64) -> core::Result<()> {
        let n3 = robot.n_tendons();
        let u = u.to_vec();
        self.call("advance", |py, o| {
            o.call_method1("advance", (out(py, u, &[n3])?, dt))?;
            Ok(())
        })
    }

    fn metrics(&mut self) -> core::Result<std::collections::BTreeMap<String, f64>> {
        self.call("metrics", |_, o| {
            if !o.hasattr("metrics")? {
                return Ok(Default::default());
            }
            o.call_method0("metrics")?.extract()
        })
    }
}

/// A closed-loop run stepped from Python (the live view, a Python plant, a notebook).
#[pyclass(name = "Session", module = "continuum_nav._core")]
pub struct PySession {
    inner: Session,
    raised: Raised,
}

impl PySession {
    /// Maps a core error, raising a Python plant's own exception as itself.
    fn fail(&self, e: core::Error) -> PyErr {
        match self.raised.lock().ok().and_then(|mut s| s.take()) {
            Some(py_err) => py_err,
            None => err(e),
        }
    }
}

fn parse_options(method: Option<&str>, seed: Option<Int>, record: bool) -> PyResult<RunOptions> {
    let seed = seed.map(|s| s.seed("seed")).transpose()?;
    let method = method.map(core::Method::parse).transpose().map_err(err)?;
    Ok(RunOptions { method, seed, record })
}

/// (M, 3) array of points \[m\].
fn points<'py>(py: Python<'py>, pts: impl Iterator<Item = Vector3<f64>>) -> PyResult<Bound<'py, PyAny>> {
    let data: Vec<f64> = pts.flat_map(|p| [p.x, p.y, p.z]).collect();
    let m = data.len() / 3;
    Ok(out(py, data, &[m, 3])?.into_any())
}

/// (K, 4) rows x, y, z, r \[m\] of spheres.
fn sphere_rows<'py>(py: Python<'py>, spheres: &[core::obstacles::Sphere]) -> PyResult<Bound<'py, PyAny>> {
    let data: Vec<f64> = spheres.iter().flat_map(|s| [s.center.x, s.center.y, s.center.z, s.radius]).collect();
    Ok(out(py, data, &[spheres.len(), 4])?.into_any())
}

#[pymethods]
impl PySession {
    /// A session of `scenario` (its method and seed overridden when given). `plant`: a plant
    /// written in Python (see the class doc); None: the scenario's own plant, which must then be
    /// the Rust constant-curvature one. `record`: keep every per-tick array for `result()`.
    #[new]
    #[pyo3(signature = (scenario, method=None, seed=None, record=true, plant=None))]
    fn new(py: Python<'_>, scenario: &PyScenario, method: Option<&str>, seed: Option<Int>, record: bool, plant: Option<Py<PyAny>>) -> PyResult<Self> {
        let options = parse_options(method, seed, record)?;
        let raised: Raised = Arc::new(Mutex::new(None));
        let inner = match plant {
            None => Session::new(&scenario.inner, options).map_err(err)?,
            Some(obj) => {
                let robot = scenario.inner.robot.build().map_err(err)?;
                let b = obj.bind(py);
                for m in ["q", "backbone", "tips", "advance"] {
                    if !b.hasattr(m)? {
                        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
                            "plant: expected an object with q(), backbone(sigmas), tips() and advance(u, dt); it has no {m}()"
                        )));
                    }
                }
                let name = if b.hasattr("name")? { b.getattr("name")?.extract::<String>()? } else { "python".to_string() };
                let mut p = PyPlant { obj, name, q: Vec::new(), sigmas: robot.backbone_sigmas(20), raised: raised.clone() };
                p.read_q(&robot).map_err(|e| raised.lock().ok().and_then(|mut s| s.take()).unwrap_or_else(|| err(e)))?;
                Session::with_plant(&scenario.inner, options, Box::new(p)).map_err(err)?
            }
        };
        Ok(PySession { inner, raised })
    }

    /// One tick; returns whether a tick is left.
    fn step(&mut self, py: Python<'_>) -> PyResult<bool> {
        let s = &mut self.inner;
        let r = py.detach(|| s.step());
        r.map_err(|e| self.fail(e))
    }

    /// Up to `ticks` ticks (fewer when the run ends); returns how many ran. With `history`,
    /// returns instead a dict of the ticks run: t (T,), clearance (T,), tip_error (T,),
    /// commands (T, 3N).
    #[pyo3(signature = (ticks, history=false))]
    fn advance<'py>(&mut self, py: Python<'py>, ticks: Int, history: bool) -> PyResult<Bound<'py, PyAny>> {
        let ticks = ticks.count("ticks", 0, usize::MAX)?;
        if !history {
            let s = &mut self.inner;
            let done = py.detach(|| s.advance(ticks)).map_err(|e| self.fail(e))?;
            return Ok(done.into_pyobject(py)?.into_any());
        }
        let n3 = self.inner.world().robot().n_tendons();
        let s = &mut self.inner;
        let r = py.detach(|| -> core::Result<Series> {
            let (mut t, mut c, mut e, mut u) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
            while t.len() < ticks && !s.done() {
                let time = s.world().time();
                s.step()?;
                t.push(time);
                c.push(s.world().clearance());
                e.push(s.world().tip_error());
                u.extend_from_slice(s.controller().command());
            }
            Ok((t, c, e, u))
        });
        let (t, c, e, u) = r.map_err(|e| self.fail(e))?;
        let k = t.len();
        let d = PyDict::new(py);
        d.set_item("t", out(py, t, &[k])?)?;
        d.set_item("clearance", out(py, c, &[k])?)?;
        d.set_item("tip_error", out(py, e, &[k])?)?;
        d.set_item("commands", out(py, u, &[k, n3])?)?;
        Ok(d.into_any())
    }

    /// Runs the remaining ticks; returns the result of the whole run.
    fn run(&mut self, py: Python<'_>) -> PyResult<PySimResult> {
        let s = &mut self.inner;
        let r = py.detach(|| -> core::Result<_> {
            while s.step()? {}
            s.take_result()
        });
        let r = r.map_err(|e| self.fail(e))?;
        build_result(py, r)
    }

    /// The result of the ticks run so far (the recorded arrays are handed over: a later call
    /// returns the ticks after this one).
    fn result(&mut self, py: Python<'_>) -> PyResult<PySimResult> {
        let r = self.inner.take_result().map_err(|e| self.fail(e))?;
        build_result(py, r)
    }

    /// The metrics of the ticks run so far (the keys of `SimResult.metrics`).
    fn metrics<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let m = self.inner.metrics().map_err(|e| self.fail(e))?;
        to_py(py, &m)
    }

    /// No tick left (the duration is over, or the goals were reached and held with stop_at_goal).
    #[getter]
    fn done(&self) -> bool {
        self.inner.done()
    }
    /// Ticks run so far.
    #[getter]
    fn tick(&self) -> usize {
        self.inner.world().tick()
    }
    /// Time of the next tick \[s\].
    #[getter]
    fn t(&self) -> f64 {
        self.inner.world().time()
    }
    /// Control period \[s\].
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.world().scenario().dt
    }
    /// The plant's name ("constant-curvature", "cosserat", ...).
    #[getter]
    fn plant(&self) -> String {
        self.inner.world().plant_name().to_string()
    }
    /// The scenario that runs (method and seed applied).
    #[getter]
    fn scenario(&self) -> PyScenario {
        PyScenario { inner: self.inner.world().scenario().clone() }
    }
    /// The navigator's settings now: the [navigator] keys, method included.
    #[getter]
    fn navigator<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, self.inner.controller().nav.config())
    }
    /// The [sensor] settings now.
    #[getter]
    fn sensor<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_py(py, &self.inner.world().scenario().sensor)
    }
    /// Body coordinates of the navigator's potential surface points (PSPs).
    #[getter]
    fn psp_sigmas(&self) -> Vec<f64> {
        self.inner.controller().nav.psp_sigmas().to_vec()
    }
    /// The robot.
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot { inner: self.inner.world().robot().clone() }
    }

    /// The state after the last tick, for drawing: t [s], tick, q_true (3N,) [m] (as the plant
    /// measures it, after the last tick's motion), q_est (3N,), readings (N, 3) of the last tick
    /// (NaN rows missing), tips_true (N, 3) of the last tick, spheres (K, 4) true, seen_spheres
    /// (K', 4) and cloud (M, 3) as the controller saw them, goal (3,), command (3N,) [m/s],
    /// info (the navigator's command info, None before the first tick), ready, active_segments,
    /// healthy, actuator (the health monitor's flag), stuck_tendons (3N bools: the columns found
    /// stuck, latched), clearance [m] and tip_error [m] of the last tick.
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let w = self.inner.world();
        let c = self.inner.controller();
        let n = w.robot().n_segments();
        let d = PyDict::new(py);
        d.set_item("t", w.time())?;
        d.set_item("tick", w.tick())?;
        d.set_item("q_true", out(py, w.q().to_vec(), &[3 * n])?)?;
        d.set_item("q_est", out(py, c.ekf.state().to_vec(), &[3 * n])?)?;
        let y = w.readings().to_vec();
        d.set_item("readings", out(py, if w.tick() == 0 { vec![f64::NAN; 3 * n] } else { y }, &[n, 3])?)?;
        d.set_item("tips_true", points(py, w.tips().iter().copied())?)?;
        d.set_item("spheres", sphere_rows(py, w.spheres())?)?;
        let seen = self.inner.seen();
        d.set_item("seen_spheres", sphere_rows(py, &seen.spheres)?)?;
        d.set_item("cloud", points(py, seen.points.iter().copied())?)?;
        let g = self.inner.goal();
        d.set_item("goal", out(py, vec![g.x, g.y, g.z], &[3])?)?;
        d.set_item("command", out(py, c.command().to_vec(), &[3 * n])?)?;
        match self.inner.info() {
            Some(i) => d.set_item("info", crate::navigation::info_dict(py, i)?)?,
            None => d.set_item("info", py.None())?,
        }
        d.set_item("ready", c.ekf.ready())?;
        d.set_item("active_segments", c.ekf.active_segments())?;
        d.set_item("healthy", c.ekf.healthy())?;
        d.set_item("actuator", c.ekf.health().flags().actuator)?;
        d.set_item("stuck_tendons", c.ekf.stuck_tendons().to_vec())?;
        d.set_item("clearance", w.clearance())?;
        d.set_item("tip_error", w.tip_error())?;
        Ok(d)
    }

    /// Puts sphere `k` at `center` (3,) [m] from the next tick on (its scripted motion stops);
    /// None gives it back its motion.
    #[pyo3(signature = (k, center=None))]
    fn place_obstacle(&mut self, k: Int, center: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let k = k.count("k", 0, usize::MAX)?;
        let c = center.map(|c| vec3(c, "center")).transpose()?;
        self.inner.world_mut().place_obstacle(k, c).map_err(err)
    }

    /// Gives every sphere back its scripted motion.
    fn restore_obstacles(&mut self) {
        self.inner.world_mut().restore_obstacles();
    }

    /// Holds the goal at `goal` (3,) [m] from the next tick on; None follows the scenario's
    /// goals again.
    #[pyo3(signature = (goal=None))]
    fn set_goal(&mut self, goal: Option<&Bound<'_, PyAny>>) -> PyResult<()> {
        let g = goal.map(|g| vec3(g, "goal")).transpose()?;
        self.inner.world_mut().set_goal(g).map_err(err)
    }

    /// Replaces the navigator: `method` (default: the current one) and the [navigator] keys as
    /// keywords (the others keep the scenario's values). Validated; on an error the old
    /// navigator stays.
    #[pyo3(signature = (method=None, **gains))]
    fn set_navigator(&mut self, py: Python<'_>, method: Option<&str>, gains: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let config = crate::navigation::config_updated(py, self.inner.controller().nav.config(), method, gains)?;
        self.inner.set_navigator(config).map_err(err)
    }

    /// Changes `[sensor]` keys (noise, dropout, outlier_rate, outlier_scale, obstacle_range,
    /// obstacle_noise, ...) from the next tick on; validated, named on an error.
    #[pyo3(signature = (**keys))]
    fn set_sensor(&mut self, py: Python<'_>, keys: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        let d = to_py(py, &self.inner.world().scenario().sensor)?.cast_into::<PyDict>()?;
        if let Some(k) = keys {
            d.update(k.as_mapping())?;
        }
        crate::convert::reject_complex(d.as_any(), "sensor")?;
        let mut de = pythonize::Depythonizer::from_object(d.as_any());
        let spec: SensorSpec = serde_path_to_error::deserialize(&mut de).map_err(|e| {
            let path = e.path().to_string();
            let key = path.trim_start_matches('.');
            let msg = e.inner().to_string().replace('`', "'");
            PyValueError::new_err(if key.is_empty() { format!("sensor: {msg}") } else { format!("sensor.{key}: {msg}") })
        })?;
        crate::convert::reject_coerced_bools(d.as_any(), &to_py(py, &spec)?, "sensor")?;
        self.inner.set_sensor(spec).map_err(err)
    }

    /// The world half alone, for a controller elsewhere (the ROS 2 sim node): what the sensors
    /// report this tick, as a dict t [s], readings (N, 3) [m] (NaN rows missing), spheres
    /// (K', 4) seen, points (M, 3) seen, goal (3,), goal_velocity (3,). Then `apply(u)`.
    fn observe<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.inner.world_mut().observe().map_err(|e| self.fail(e))?;
        let y = self.inner.world().readings().to_vec();
        let n = y.len() / 3;
        let d = PyDict::new(py);
        d.set_item("t", o.t)?;
        d.set_item("readings", out(py, y, &[n, 3])?)?;
        d.set_item("spheres", sphere_rows(py, &o.seen.spheres)?)?;
        d.set_item("points", points(py, o.seen.points.iter().copied())?)?;
        d.set_item("goal", out(py, o.goal.iter().copied().collect(), &[3])?)?;
        d.set_item("goal_velocity", out(py, o.goal_velocity.iter().copied().collect(), &[3])?)?;
        Ok(d)
    }

    /// Applies the tendon rates `u` (3N,) [m/s] of an external controller to the observed tick
    /// (judged without an estimate), each clipped to its segment's rate limit (an external
    /// command is not trusted to respect it); None: no command arrived (zero rates). Returns
    /// whether a tick is left.
    #[pyo3(signature = (u=None))]
    fn apply(&mut self, u: Option<&Bound<'_, PyAny>>) -> PyResult<bool> {
        let robot = self.inner.world().robot();
        let n3 = robot.n_tendons();
        let mut rates = match u {
            Some(u) => {
                let a = arr(u, "u")?;
                if a.shape != [n3] {
                    return Err(bad_shape("u", &format!("({n3},) tendon rates [m/s]"), &a.shape));
                }
                a.data
            }
            None => vec![0.0; n3],
        };
        for (j, v) in rates.iter_mut().enumerate() {
            let lim = robot.segments()[j / 3].rate_max;
            *v = v.clamp(-lim, lim);
        }
        self.inner.world_mut().apply(&rates, None).map_err(|e| self.fail(e))
    }

    fn __repr__(&self) -> String {
        let w = self.inner.world();
        format!("Session(plant={:?}, method={:?}, tick={}, done={})", w.plant_name(), w.scenario().navigator.method.name(), w.tick(), w.done())
    }
}
