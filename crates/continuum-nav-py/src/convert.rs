//! Conversions between Python values and the core's types: float64 arrays in and out, tendon
//! states, body coordinates, 3-vectors, and plain data through serde (pythonize).

use continuum_nav_core as core;
use numpy::{PyArray1, PyArrayDyn, PyArrayMethods, PyReadonlyArrayDyn, PyUntypedArrayMethods};
use nalgebra::Vector3;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;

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

/// A float64 array copied out of any array-like: (shape, row-major data).
pub struct Arr {
    pub shape: Vec<usize>,
    pub data: Vec<f64>,
}

pub fn arr(obj: &Bound<'_, PyAny>, name: &str) -> PyResult<Arr> {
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

