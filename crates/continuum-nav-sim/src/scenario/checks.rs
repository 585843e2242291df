//! Value checks of scenario keys: each error names the key path and what was expected.

use continuum_nav_core::error::{num, MAX_COORDINATE, MAX_SCALE};
use continuum_nav_core::{Error, Result};

pub(crate) fn scenario_err(key: &str, expected: &str, got: impl std::fmt::Display) -> Error {
    Error::Scenario(format!("{key}: expected {expected}, got {got}"))
}

/// A positive scale (a time, a distance, a speed) up to [`MAX_SCALE`].
pub(crate) fn check_pos(key: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v > 0.0) {
        Err(scenario_err(key, "a positive finite number", num(v)))
    } else if v > MAX_SCALE {
        Err(scenario_err(key, &format!("at most {MAX_SCALE:e}"), num(v)))
    } else {
        Ok(())
    }
}

/// A non-negative scale up to [`MAX_SCALE`].
pub(crate) fn check_nonneg(key: &str, v: f64) -> Result<()> {
    if !(v.is_finite() && v >= 0.0) {
        Err(scenario_err(key, "a non-negative finite number", num(v)))
    } else if v > MAX_SCALE {
        Err(scenario_err(key, &format!("at most {MAX_SCALE:e}"), num(v)))
    } else {
        Ok(())
    }
}

/// A period \[s\] of at least 1 us (and at most [`MAX_SCALE`]): the angular rate stays finite.
pub(crate) fn check_period(key: &str, v: f64) -> Result<()> {
    check_pos(key, v)?;
    if v < 1e-6 {
        return Err(scenario_err(key, "a period of at least 1e-6 s", num(v)));
    }
    Ok(())
}

pub(crate) fn check_prob(key: &str, v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=1.0).contains(&v) {
        Ok(())
    } else {
        Err(scenario_err(key, "a probability in [0, 1]", v))
    }
}

/// Finite coordinates of magnitude at most [`MAX_COORDINATE`].
pub(crate) fn check_vec(key: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        None => {}
        Some(i) => return Err(scenario_err(&format!("{key}[{i}]"), "a finite number", v[i])),
    }
    match v.iter().position(|x| x.abs() > MAX_COORDINATE) {
        None => Ok(()),
        Some(i) => Err(scenario_err(&format!("{key}[{i}]"), &format!("a coordinate within +-{MAX_COORDINATE:e}"), num(v[i]))),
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
