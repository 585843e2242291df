//! Conversions between Python values and the core's types: float64 arrays in and out, tendon
//! states, body coordinates, 3-vectors, and plain data through serde (pythonize).

use continuum_nav_core as core;
use nalgebra::Vector3;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use pyo3::exceptions::{PyOverflowError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyComplex, PyFloat, PyInt};

/// Core errors as Python exceptions: bad input is a ValueError naming the argument or key.
pub fn err(e: core::Error) -> PyErr {
    match e {
        core::Error::Numerical(_) => PyRuntimeError::new_err(e.to_string()),
        _ => PyValueError::new_err(e.to_string()),
    }
}

/// A Rust value as plain Python data (dicts, lists, floats; infinity stays infinity). Fixed-size
/// arrays come out as lists, as in the TOML and JSON forms (pythonize makes them tuples).
pub fn to_py<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let obj = pythonize::pythonize(py, value).map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
    as_lists(obj)
}

fn as_lists(obj: Bound<'_, PyAny>) -> PyResult<Bound<'_, PyAny>> {
    use pyo3::types::{PyDict, PyList, PyTuple};
    if let Ok(d) = obj.cast::<PyDict>() {
        for (k, v) in d.iter() {
            d.set_item(k, as_lists(v)?)?;
        }
        Ok(obj)
    } else if obj.is_instance_of::<PyTuple>() || obj.is_instance_of::<PyList>() {
        let items = obj.try_iter()?.map(|v| as_lists(v?)).collect::<PyResult<Vec<_>>>()?;
        Ok(PyList::new(obj.py(), items)?.into_any())
    } else {
        Ok(obj)
    }
}

/// The type name of a Python value, for error messages.
fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type().name().map(|n| n.to_string()).unwrap_or_default()
}

/// Whether `obj` is a numpy scalar or array of dtype kind `kinds` (e.g. "b" bool, "c" complex).
fn numpy_kind_in(obj: &Bound<'_, PyAny>, kinds: &str) -> bool {
    obj.getattr("dtype").and_then(|d| d.getattr("kind")).and_then(|k| k.extract::<String>()).is_ok_and(|k| kinds.contains(k.as_str()))
}

/// A real-number argument: a float, an int or anything with `__float__`, but never a bool
/// (`True` is not 1.0) nor a complex number. An int too large for a float reads as +-inf, which
/// the callee's own range check then rejects with its name. Extraction never fails: a value of
/// the wrong type is kept as its description and [`Real::get`] raises the TypeError naming the
/// argument (PyO3 would only attach the name as a note).
#[derive(Debug, Clone, PartialEq)]
pub struct Real(Result<f64, String>);

impl Real {
    pub const fn new(v: f64) -> Self {
        Real(Ok(v))
    }
    /// The value, or a TypeError naming `name`.
    pub fn get(&self, name: &str) -> PyResult<f64> {
        self.0.clone().map_err(|what| PyTypeError::new_err(format!("{name}: expected a real number, got {what}")))
    }
    fn read(obj: &Bound<'_, PyAny>) -> Result<f64, String> {
        if let Ok(f) = obj.cast::<PyFloat>() {
            return Ok(f.value());
        }
        if obj.is_instance_of::<PyBool>() || numpy_kind_in(obj, "b") {
            return Err(format!("a bool ({})", type_name(obj)));
        }
        if obj.is_instance_of::<PyComplex>() || numpy_kind_in(obj, "c") {
            return Err(format!("a complex number ({})", type_name(obj)));
        }
        match obj.extract::<f64>() {
            Ok(v) => Ok(v),
            Err(e) if e.is_instance_of::<PyOverflowError>(obj.py()) && obj.is_instance_of::<PyInt>() => {
                Ok(if obj.lt(0).unwrap_or(false) { f64::NEG_INFINITY } else { f64::INFINITY })
            }
            Err(_) => Err(type_name(obj)),
        }
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Real {
    type Error = PyErr;
    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        Ok(Real(Real::read(&obj)))
    }
}

/// An optional real argument (None: the default).
pub fn opt_real(v: Option<Real>, name: &str) -> PyResult<Option<f64>> {
    v.map(|r| r.get(name)).transpose()
}

/// An integer argument (a count, a seed): a Python or numpy int, never a bool nor a float. Its
/// type and range are checked by [`Int::count`] / [`Int::seed`], with an error that names the
/// argument: a TypeError for a non-integer, a ValueError out of range (also for ints beyond
/// 128 bits: no OverflowError).
#[derive(Debug, Clone, PartialEq)]
#[allow(clippy::enum_variant_names)] // `Int::NotInt` reads as what it holds
pub enum Int {
    Value(i128),
    /// Beyond the i128 range: too large (true) or too small (false).
    Huge(bool),
    /// Not an integer: what it was.
    NotInt(String),
}

impl Int {
    pub const fn new(v: i128) -> Self {
        Int::Value(v)
    }
    fn text(&self) -> String {
        match self {
            Int::Value(v) => v.to_string(),
            Int::Huge(true) => "an integer above 2**127".into(),
            Int::Huge(false) => "an integer below -2**127".into(),
            Int::NotInt(what) => what.clone(),
        }
    }
    fn check_type(&self, name: &str) -> PyResult<()> {
        match self {
            Int::NotInt(what) => Err(PyTypeError::new_err(format!("{name}: expected an integer, got {what}"))),
            _ => Ok(()),
        }
    }
    /// The value in `[lo, hi]`, else an error naming `name`.
    pub fn count(&self, name: &str, lo: usize, hi: usize) -> PyResult<usize> {
        self.check_type(name)?;
        match self {
            Int::Value(v) if (lo as i128..=hi as i128).contains(v) => Ok(*v as usize),
            _ => Err(PyValueError::new_err(format!("{name}: expected a count in [{lo}, {hi}], got {}", self.text()))),
        }
    }
    /// A seed in `[0, 2**64)`, else an error naming `name`.
    pub fn seed(&self, name: &str) -> PyResult<u64> {
        self.check_type(name)?;
        match self {
            Int::Value(v) if (0..=u64::MAX as i128).contains(v) => Ok(*v as u64),
            _ => Err(PyValueError::new_err(format!("{name}: expected an integer in [0, 2**64), got {}", self.text()))),
        }
    }
}

impl<'a, 'py> FromPyObject<'a, 'py> for Int {
    type Error = PyErr;
    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        if obj.is_instance_of::<PyBool>() || numpy_kind_in(&obj, "b") {
            return Ok(Int::NotInt(format!("a bool ({})", type_name(&obj))));
        }
        if !(obj.is_instance_of::<PyInt>() || numpy_kind_in(&obj, "iu")) {
            return Ok(Int::NotInt(type_name(&obj)));
        }
        Ok(match obj.extract::<i128>() {
            Ok(v) => Int::Value(v),
            Err(_) => Int::Huge(!obj.lt(0).unwrap_or(false)),
        })
    }
}

/// Complex numbers (Python's or numpy's) anywhere in plain data, before it is deserialized:
/// pythonize would read numpy's as their real part and fail on Python's with a message that
/// names no key. A TypeError naming the key path.
pub fn reject_complex(input: &Bound<'_, PyAny>, path: &str) -> PyResult<()> {
    use pyo3::types::{PyDict, PyList, PyTuple};
    if input.is_instance_of::<PyComplex>() || numpy_kind_in(input, "c") {
        let name = if path.is_empty() { "value" } else { path };
        return Err(PyTypeError::new_err(format!("{name}: expected a real number, got a complex number")));
    }
    if let Ok(d) = input.cast::<PyDict>() {
        for (k, v) in d.iter() {
            let key = k.str()?.to_string();
            reject_complex(&v, &if path.is_empty() { key } else { format!("{path}.{key}") })?;
        }
    } else if input.is_instance_of::<PyList>() || input.is_instance_of::<PyTuple>() {
        for (i, v) in input.try_iter()?.enumerate() {
            reject_complex(&v?, &format!("{path}[{i}]"))?;
        }
    }
    Ok(())
}

/// Plain data deserialized through pythonize reads a bool (Python's or numpy's) as 1.0 or 0.0
/// where a number is expected, and a number as a bool where a boolean is. Walks the input beside
/// the value it gave (`output`, serialized back): a bool in the input whose counterpart is not a
/// bool, or a non-bool whose counterpart is one, is an error naming its key path (a TypeError
/// here; the scenario tables re-raise it as a ValueError, as every other wrong-typed file key).
pub fn reject_coerced_bools(input: &Bound<'_, PyAny>, output: &Bound<'_, PyAny>, path: &str) -> PyResult<()> {
    use pyo3::types::{PyDict, PyList, PyTuple};
    let name = || if path.is_empty() { "value".to_string() } else { path.to_string() };
    if numpy_kind_in(input, "b") && !input.hasattr("__len__")? && !output.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err(format!("{}: expected a number, got a bool", name())));
    }
    if output.is_instance_of::<PyBool>() && !input.is_instance_of::<PyBool>() && !numpy_kind_in(input, "b") {
        let got = input.repr().map(|r| r.to_string()).unwrap_or_else(|_| type_name(input));
        return Err(PyTypeError::new_err(format!("{}: expected a boolean (true or false), got {got}", name())));
    }
    if input.is_instance_of::<PyBool>() {
        if !output.is_instance_of::<PyBool>() {
            return Err(PyTypeError::new_err(format!("{}: expected a number, got a bool", if path.is_empty() { "value" } else { path })));
        }
        return Ok(());
    }
    if let (Ok(a), Ok(b)) = (input.cast::<PyDict>(), output.cast::<PyDict>()) {
        for (k, v) in a.iter() {
            if let Some(w) = b.get_item(&k)? {
                let key = k.str()?.to_string();
                reject_coerced_bools(&v, &w, &if path.is_empty() { key } else { format!("{path}.{key}") })?;
            }
        }
    } else if (input.is_instance_of::<PyList>() || input.is_instance_of::<PyTuple>()) && output.is_instance_of::<PyList>() {
        for (i, (v, w)) in input.try_iter()?.zip(output.try_iter()?).enumerate() {
            reject_coerced_bools(&v?, &w?, &format!("{path}[{i}]"))?;
        }
    }
    Ok(())
}

/// A float64 array copied out of any array-like: (shape, row-major data).
pub struct Arr {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

pub fn arr(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Arr> {
    // A masked array's mask would be dropped silently, a complex array's imaginary part and a
    // bool array's meaning too: all three are type errors, not numbers.
    if obj.hasattr("mask")? && obj.hasattr("dtype")? {
        return Err(PyTypeError::new_err(format!("{name}: expected an array of real numbers, got a masked array (fill or compress it first)")));
    }
    if numpy_kind_in(obj, "bc") || obj.is_instance_of::<PyBool>() || obj.is_instance_of::<PyComplex>() {
        return Err(PyTypeError::new_err(format!("{name}: expected an array of real numbers, got {}", kind_text(obj))));
    }
    if let Ok(a) = obj.extract::<PyReadonlyArrayDyn<'_, f64>>() {
        let shape = a.shape().to_vec();
        let data = match a.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => a.as_array().iter().copied().collect(),
        };
        return Ok(Arr { shape, data });
    }
    let np = obj.py().import("numpy")?;
    // Nested lists: look at what numpy makes of them before casting (bools, complex numbers).
    if let Ok(raw) = np.call_method1("asarray", (obj,)) {
        if numpy_kind_in(&raw, "bc") {
            return Err(PyTypeError::new_err(format!("{name}: expected an array of real numbers, got {}", kind_text(&raw))));
        }
    }
    let conv = np.call_method1("ascontiguousarray", (obj, "float64")).map_err(|e| {
        let msg = format!("{name}: expected an array of real numbers, got {} ({})", type_name(obj), e.value(obj.py()).to_string().lines().next().unwrap_or(""));
        if e.is_instance_of::<PyTypeError>(obj.py()) {
            PyTypeError::new_err(msg)
        } else {
            PyValueError::new_err(msg)
        }
    })?;
    let a = conv.extract::<PyReadonlyArrayDyn<'_, f64>>()?;
    Ok(Arr { shape: a.shape().to_vec(), data: a.as_slice()?.to_vec() })
}

fn kind_text(obj: &Bound<'_, PyAny>) -> String {
    if numpy_kind_in(obj, "b") || obj.is_instance_of::<PyBool>() {
        "bools".into()
    } else if numpy_kind_in(obj, "c") || obj.is_instance_of::<PyComplex>() {
        "complex numbers".into()
    } else {
        type_name(obj)
    }
}

pub fn shape_str(s: &[usize]) -> String {
    format!("({})", s.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(", "))
}

pub fn bad_shape(name: &str, expected: &str, got: &[usize]) -> PyErr {
    PyValueError::new_err(format!("{name}: expected shape {expected}, got {}", shape_str(got)))
}

pub fn out<'py>(py: Python<'py>, data: Vec<f64>, shape: &[usize]) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    PyArray1::from_vec(py, data).reshape(shape.to_vec())
}

/// Tendon states: (3N,) -> one state, (T, 3N) -> a batch. Returns (states, batch shape prefix).
pub fn states(robot: &core::Robot, obj: &Bound<'_, PyAny>, name: &str) -> PyResult<(Vec<Vec<f64>>, Vec<usize>)> {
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
pub fn single_state(robot: &core::Robot, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    let (mut qs, pre) = states(robot, obj, "q")?;
    if !pre.is_empty() {
        return Err(bad_shape("q", &format!("({},)", robot.n_tendons()), &[pre[0], robot.n_tendons()]));
    }
    Ok(qs.remove(0))
}

/// sigma: a float -> scalar, array -> (M,).
pub fn sigmas(robot: &core::Robot, obj: &Bound<'_, PyAny>) -> PyResult<(Vec<f64>, Option<Vec<usize>>)> {
    if obj.is_instance_of::<PyBool>() {
        return Err(PyTypeError::new_err("sigma: expected a body coordinate (a float or an array of floats), got a bool"));
    }
    if let Ok(v) = Real::read(obj) {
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

pub fn vec3(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Vector3<f64>> {
    let a = arr(obj, name)?;
    if a.shape != [3] {
        return Err(bad_shape(name, "(3,)", &a.shape));
    }
    if a.data.iter().any(|v| !v.is_finite()) {
        return Err(PyValueError::new_err(format!("{name}: expected finite numbers")));
    }
    Ok(Vector3::new(a.data[0], a.data[1], a.data[2]))
}
