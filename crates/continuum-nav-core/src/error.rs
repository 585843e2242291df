//! The one error type of the core: every fallible public function returns [`Result`].

use thiserror::Error;

/// Errors raised by the core. Each names the argument (or scenario key) at fault and what was
/// expected, so that the Python layer can surface it verbatim as a `ValueError`.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum Error {
    /// An argument had the wrong shape, range or value.
    #[error("{name}: expected {expected}, got {got}")]
    InvalidArgument {
        name: String,
        expected: String,
        got: String,
    },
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
    Error::InvalidArgument {
        name: name.to_string(),
        expected: expected.into(),
        got: got.to_string(),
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

/// Fails unless `v` is positive and finite.
pub(crate) fn check_positive(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(name, "a positive finite number", v))
    }
}

/// Fails unless `v` is non-negative and finite.
pub(crate) fn check_non_negative(name: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(invalid(name, "a non-negative finite number", v))
    }
}
