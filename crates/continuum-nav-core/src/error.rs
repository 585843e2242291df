//! The one error type of the core: every fallible public function returns [`Result`].

use thiserror::Error;

/// Errors raised by the core. Each names the argument (or scenario key) at fault and what was
/// expected, so that the Python layer can surface it verbatim as a `ValueError`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// An argument had the wrong shape, range or value.
    #[error("{name}: expected {expected}, got {got}")]
    InvalidArgument { name: String, expected: String, got: String },
    /// A scenario file or dictionary could not be parsed or failed validation.
    #[error("scenario: {0}")]
    Scenario(String),
    /// A numerical failure that the inputs did not announce (e.g. a singular innovation).
    #[error("numerical failure in {0}")]
    Numerical(String),
}

/// Result alias of the core.
pub type Result<T> = std::result::Result<T, Error>;

/// Shorthand for an [`Error::InvalidArgument`].
pub(crate) fn invalid(name: &str, expected: impl Into<String>, got: impl std::fmt::Display) -> Error {
    Error::InvalidArgument { name: name.to_string(), expected: expected.into(), got: got.to_string() }
}

/// A number for a message: plain in the usual range, in exponent form when huge or tiny (a
/// subnormal would print hundreds of digits).
pub fn num(v: f64) -> String {
    if v != 0.0 && v.is_finite() && !(1e-4..1e6).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// Fails unless every value of `values` is finite.
pub(crate) fn check_finite(name: &str, values: &[f64]) -> Result<()> {
    match values.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(i) => Err(invalid(name, "finite numbers", format!("{} at index {i}", values[i]))),
    }
}

/// Fails unless `values` has exactly `len` entries.
pub(crate) fn check_len(name: &str, values: &[f64], len: usize) -> Result<()> {
    if values.len() == len {
        Ok(())
    } else {
        Err(invalid(name, format!("{len} values"), format!("{}", values.len())))
    }
}

/// Largest value of a gain, speed or distance scale of the navigator and of the field functions:
/// far above any tuning, and small enough that no product of them overflows.
pub const MAX_SCALE: f64 = 1e6;

/// Largest coordinate magnitude of a goal or obstacle \[m\] (and of a goal velocity \[m/s\]):
/// squared distances and sums of them stay far from overflow.
pub const MAX_COORDINATE: f64 = 1e6;

/// Fails unless `v` is positive, finite and at most [`MAX_SCALE`].
pub(crate) fn check_positive(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        Err(invalid(name, "a positive finite number", num(v)))
    } else {
        check_at_most(name, v, MAX_SCALE)
    }
}

/// Fails when `v` exceeds `max`.
pub(crate) fn check_at_most(name: &str, v: f64, max: f64) -> Result<()> {
    if v <= max {
        Ok(())
    } else {
        Err(invalid(name, format!("at most {max:e}"), num(v)))
    }
}

/// Fails unless `v` is non-negative, finite and at most [`MAX_SCALE`].
pub(crate) fn check_non_negative(name: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        Err(invalid(name, "a non-negative finite number", num(v)))
    } else {
        check_at_most(name, v, MAX_SCALE)
    }
}

/// Fails unless every value is finite with magnitude at most [`MAX_COORDINATE`].
pub(crate) fn check_coordinates(name: &str, values: &[f64]) -> Result<()> {
    check_finite(name, values)?;
    match values.iter().position(|v| v.abs() > MAX_COORDINATE) {
        None => Ok(()),
        Some(i) => Err(invalid(name, format!("coordinates within +-{MAX_COORDINATE:e}"), format!("{} at index {i}", num(values[i])))),
    }
}
