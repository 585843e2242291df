//! Scenario files (issue 14): every error names its key path, tables are read by name only, and
//! what validates runs.

use continuum_nav_sim::{run, RunOptions, Scenario};

const MINIMAL: &str = "[[goals]]\nposition = [0.05, 0.0, 0.25]\n";

fn err(text: &str) -> String {
    Scenario::from_toml(text).unwrap_err().to_string()
}

#[test]
fn tables_are_not_read_positionally() {
    assert!(err(&format!("robot = [2, 0.5]\n{MINIMAL}")).starts_with("scenario: robot: invalid type: a list, expected a table"));
    let e = Scenario::from_json(r#"{"goals": [[[0.05, 0, 0.25]]]}"#).unwrap_err().to_string();
    assert!(e.starts_with("scenario: goals[0]: invalid type: a list"), "{e}");
    let e = Scenario::from_json(r#"{"goals": [{"circle": [[0, 0, 0.25], 0.02, 10.0]}]}"#).unwrap_err().to_string();
    assert!(e.starts_with("scenario: goals[0].circle: invalid type: a list"), "{e}");
    // By name they parse, and round-trip.
    let s = Scenario::from_toml(&format!("[robot]\nsegments = 2\n[[robot.segment]]\nlength = 0.1\n{MINIMAL}")).unwrap();
    assert_eq!(Scenario::from_toml(&s.to_toml().unwrap()).unwrap(), s);
}

#[test]
fn syntax_errors_and_missing_keys_name_the_key_path() {
    assert!(err(&format!("[robot]\nlength = 0.1 = 2\n{MINIMAL}")).starts_with("scenario: robot.length: "));
    assert!(err(&format!("{MINIMAL}[[goals]]\nposition = [0.0, 0.0\n")).starts_with("scenario: goals[1].position: "));
    assert!(err(&format!("{MINIMAL}[[goals]]\nhold = 1.0\n[goals.circle]\ncenter = [0, 0, 0.2] 3\n")).starts_with("scenario: goals[1].circle.center: "));
    assert!(err("dt = 0.01\n").starts_with("scenario: goals: missing field 'goals'"));
    let e = err(&format!("{MINIMAL}[[obstacles]]\ncenter = [0.0, 0.0]\nradius = 0.01\n"));
    assert!(e.starts_with("scenario: obstacles[0].center: invalid length 2"), "{e}");
}

#[test]
fn bounds_fail_in_validate_and_what_validates_runs() {
    assert!(err(&format!("[robot]\ntendon_offset = 5e-324\n{MINIMAL}")).starts_with("scenario: robot.tendon_offset: expected at least 1e-6 m"));
    assert!(err(&format!(
        "{MINIMAL}[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.01\nsinusoid = {{ amplitude = [0.01, 0, 0], period = 1.0, phase = nan }}\n"
    ))
    .starts_with("scenario: obstacles[0].sinusoid.phase: expected a finite angle"));
    assert!(err(&format!("{MINIMAL}[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.01\nsinusoid = {{ amplitude = [0.01, 0, 0], period = 1e-300 }}\n"))
        .starts_with("scenario: obstacles[0].sinusoid.period: expected a period of at least 1e-6 s"));
    assert!(err("[[goals]]\nposition = [1e300, 0.0, 0.25]\n").starts_with("scenario: goals[0].position[0]: expected a coordinate within +-1e6"));
    assert!(err(&format!("[sensor]\nnoise = 1e6\n{MINIMAL}")).starts_with("scenario: sensor.noise: expected at most 1e3 m"));
    // The extremes that validate still run to finite numbers.
    let s = Scenario::from_toml(
        "duration = 0.05\n[robot]\nlength = 1e-4\ntendon_offset = 1e-6\nradius = 0.0\n[sensor]\nnoise = 1e3\n[[goals]]\nposition = [1e6, -1e6, 1e6]\n[[obstacles]]\ncenter = [0.0, 0.0, 1e-4]\nradius = 1e6\n"
    )
    .unwrap();
    let r = run(&s, RunOptions { method: None, seed: None, record: true }).unwrap();
    assert!(r.arrays.q_true.iter().chain(&r.arrays.commands).chain(&r.arrays.q_est).all(|v| v.is_finite()));
}
