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

/// A deserializer's message in the scenario's own words: the value kinds a file holds (a number,
/// an integer, a boolean, a list, a table, text) instead of Rust type names (`f64`, `usize`,
/// `sequence`), and what the Python bridge says (`TypeError: must be real number, not str`)
/// likewise.
pub(crate) fn plain_words(message: &str) -> String {
    let mut m = message.trim().to_string();
    for prefix in ["TypeError: ", "ValueError: ", "OverflowError: "] {
        if let Some(rest) = m.strip_prefix(prefix) {
            m = rest.to_string();
        }
    }
    if m.contains("UnicodeEncodeError") || m.contains("surrogates not allowed") {
        return "expected text of valid Unicode (a lone UTF-16 surrogate such as \\ud800 is none)".into();
    }
    if m.contains("surrogate") || m.contains("hex escape") || m.contains("unicode hexadecimal") {
        return format!("expected text of valid Unicode (a lone UTF-16 surrogate such as \\ud800 is none): {m}");
    }
    if let Some(kind) = m.strip_prefix("must be real number, not ") {
        return format!("expected a number, got {}", py_kind(kind));
    }
    if m.contains("cannot be interpreted as an integer") || m.starts_with("'float' object") {
        return "expected an integer, got a fractional number".into();
    }
    // "expected sequence of length 3, got 2" (pythonize), "expected an array of length 3" (serde)
    for lead in ["expected sequence of length ", "expected an array of length "] {
        if let Some(pos) = m.find(lead) {
            let rest = &m[pos + lead.len()..];
            let n: String = rest.chars().take_while(|c| c.is_ascii_digit()).collect();
            let tail = &rest[n.len()..];
            let tail = match tail.strip_prefix(", got ") {
                Some(g) => format!(", got {g} values"),
                None => tail.to_string(),
            };
            m = format!("{}expected a list of {n} numbers{tail}", &m[..pos]);
        }
    }
    // `expected X` at the end of serde's "invalid type: ..., expected X" / "invalid value: ...".
    const EXPECTED: [(&str, &str); 16] = [
        ("expected f64", "expected a number"),
        ("expected f32", "expected a number"),
        ("expected usize", "expected a non-negative integer"),
        ("expected u64", "expected a non-negative integer"),
        ("expected u32", "expected a non-negative integer"),
        ("expected u16", "expected a non-negative integer"),
        ("expected u8", "expected a non-negative integer"),
        ("expected i64", "expected an integer"),
        ("expected i32", "expected an integer"),
        ("expected a boolean", "expected a boolean (true or false)"),
        ("expected bool", "expected a boolean (true or false)"),
        ("expected a sequence", "expected a list"),
        ("expected a string", "expected text (a quoted string)"),
        ("expected a borrowed string", "expected text (a quoted string)"),
        ("expected an array of tables", "expected a list of tables"),
        ("expected a table of named keys", "expected a table of named keys"),
    ];
    for (rust, plain) in EXPECTED {
        if let Some(pos) = m.find(rust) {
            let end = pos + rust.len();
            // whole words only: `expected u8` must not match `expected u80`
            if !m[end..].starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_') {
                m = format!("{}{plain}{}", &m[..pos], &m[end..]);
                break;
            }
        }
    }
    // what was found: "invalid type: sequence" -> "invalid type: a list"
    for (rust, plain) in [
        ("invalid type: sequence", "invalid type: a list"),
        ("invalid type: map", "invalid type: a table"),
        ("invalid type: floating point", "invalid type: the number"),
        ("invalid type: integer", "invalid type: the integer"),
        ("invalid type: boolean", "invalid type: the boolean"),
        ("invalid type: string", "invalid type: the text"),
        ("invalid value: integer", "invalid value: the integer"),
        ("invalid value: floating point", "invalid value: the number"),
    ] {
        if let Some(rest) = m.strip_prefix(rust) {
            m = format!("{plain}{rest}");
            break;
        }
    }
    m
}

/// A Python type name in the scenario's words.
fn py_kind(kind: &str) -> &str {
    match kind {
        "str" => "text",
        "list" | "tuple" => "a list",
        "dict" => "a table",
        "NoneType" => "nothing (None)",
        other => other,
    }
}
