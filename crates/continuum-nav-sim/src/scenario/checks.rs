//! Value checks of scenario keys: each error names the key path and what was expected.

use continuum_nav_core::{Error, Result};

pub(crate) fn scenario_err(key: &str, expected: &str, got: impl std::fmt::Display) -> Error {
    Error::Scenario(format!("{key}: expected {expected}, got {got}"))
}

pub(crate) fn check_pos(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(scenario_err(key, "a positive finite number", v))
    }
}

pub(crate) fn check_nonneg(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(scenario_err(key, "a non-negative finite number", v))
    }
}

pub(crate) fn check_prob(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(scenario_err(key, "a probability in [0, 1]", v))
    }
}

pub(crate) fn check_vec(key: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(i) => Err(scenario_err(&format!("{key}[{i}]"), "a finite number", v[i])),
    }
}

/// An algorithm's own validation error, re-keyed under its table: `gain: ...` from the navigator
/// becomes `navigator.gain: ...`.
pub(crate) fn within(table: &str) -> impl Fn(Error) -> Error + '_ {
    move |e| match e {
        Error::InvalidArgument { name, expected, got } => Error::Scenario(format!("{table}.{name}: expected {expected}, got {got}")),
        Error::Scenario(m) => Error::Scenario(format!("{table}.{m}")),
        other => other,
    }
}
