//! Scenario files: parsing, key paths in errors, validation by the owning configs, round trips.

use continuum_nav_sim::scenario::{GoalTarget, Motion};
use continuum_nav_sim::Scenario;

const MINIMAL: &str = "[[goals]]\nposition = [0.05, 0.0, 0.25]\n";

fn err(text: &str) -> String {
    Scenario::from_toml(text).unwrap_err().to_string()
}

#[test]
fn bad_navigator_and_estimator_values_name_their_key() {
    for (table, key, value) in [
        ("navigator", "gain", "-1.0"),
        ("navigator", "rho0", "0.0"),
        ("navigator", "rb", "-1.0"),
        ("navigator", "max_tip_speed", "-5.0"),
        ("navigator", "damping", "-1.0"),
        ("navigator", "psp_per_segment", "1000000000"),
        ("estimator", "threshold", "0.0"),
        ("estimator", "error_smoothing", "1.0"),
        ("sensor", "dropout", "1.5"),
        ("sensor", "points_per_obstacle", "10000000000"),
        ("plant", "elements_per_segment", "1"),
    ] {
        let e = err(&format!("{MINIMAL}[{table}]\n{key} = {value}\n"));
        assert!(e.starts_with(&format!("scenario: {table}.{key}: expected")), "{e}");
    }
}

#[test]
fn structural_errors_name_the_key_path() {
    let e = err("[[goals]]\nposition = [0.0, 0.0, 0.2]\ncircle = { center = [0.0, 0.0, 0.2], radius = 0.01, period = 1.0 }\n");
    assert!(e.contains("goals[0]: expected exactly one of 'position' and 'circle', got both"), "{e}");
    let e = err(&format!("{MINIMAL}[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.01\nwaypoints = [[0.0, 0.1, 0.1]]\n"));
    assert!(e.contains("obstacles[0].speed: expected a speed"), "{e}");
    let e = err(&format!("{MINIMAL}[[obstacles]]\ncenter = [0.0, 0.1]\nradius = 0.01\n"));
    assert!(e.contains("obstacles[0].center"), "{e}");
    let e = err("[robot]\nsegments = 1000000000\n[[goals]]\nposition = [0.0, 0.0, 0.2]\n");
    assert!(e.contains("robot.segments: expected at most 100 segments"), "{e}");
}

#[test]
fn goals_and_motions_are_typed_and_round_trip_through_toml_and_json() {
    let text = format!(
        "{MINIMAL}[[goals]]\ncircle = {{ center = [0.0, 0.0, 0.25], radius = 0.02, period = 4.0 }}\n\
         [[obstacles]]\ncenter = [0.05, 0.0, 0.15]\nradius = 0.02\nwaypoints = [[0.0, 0.05, 0.15]]\nspeed = 0.01\npath = \"pingpong\"\n\
         [[obstacles]]\ncenter = [0.0, 0.05, 0.1]\nradius = 0.01\nsinusoid = {{ amplitude = [0.01, 0.0, 0.0], period = 2.0 }}\n"
    );
    let s = Scenario::from_toml(&text).unwrap();
    assert!(matches!(s.goals[0].target, GoalTarget::Position(_)));
    assert!(matches!(s.goals[1].target, GoalTarget::Circle(_)));
    assert!(matches!(s.obstacles[0].motion, Motion::Waypoints { .. }));
    assert!(matches!(s.obstacles[1].motion, Motion::Sinusoid(_)));
    assert_eq!(Scenario::from_toml(&s.to_toml().unwrap()).unwrap(), s);
    assert_eq!(Scenario::from_json(&s.to_json().unwrap()).unwrap(), s);
    assert_eq!(Scenario::from_text(&s.to_json().unwrap()).unwrap(), s);
}

#[test]
fn obstacle_motion_follows_its_path() {
    let s = Scenario::from_toml(&format!(
        "{MINIMAL}[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.01\nwaypoints = [[0.1, 0.0, 0.1]]\nspeed = 0.01\npath = \"pingpong\"\nstart = 1.0\n"
    ))
    .unwrap();
    let o = &s.obstacles[0];
    assert_eq!(o.center_at(0.5).x, 0.0);
    assert!((o.center_at(6.0).x - 0.05).abs() < 1e-12);
    assert!((o.center_at(11.0).x - 0.1).abs() < 1e-12);
    assert!((o.center_at(16.0).x - 0.05).abs() < 1e-12);
}

#[test]
fn per_segment_tables_take_the_uniform_keys_they_leave_out() {
    let s = Scenario::from_toml(&format!(
        "[robot]\nradius = 0.01\n[[robot.segment]]\nlength = 0.12\n[[robot.segment]]\nlength = 0.08\ntendon_max = 0.005\n{MINIMAL}"
    ))
    .unwrap();
    let r = s.robot.build().unwrap();
    let segs = r.segments();
    assert_eq!(segs.len(), 2);
    assert_eq!((segs[0].length, segs[0].radius, segs[0].tendon_offset), (0.12, 0.01, 0.01));
    assert!((segs[0].tendon_max - 0.018).abs() < 1e-15 && (segs[1].tendon_max - 0.005).abs() < 1e-15);
    let e = err(&format!("[[robot.segment]]\nlength = -0.1\n{MINIMAL}"));
    assert!(e.contains("robot.segment[0].length: expected a positive"), "{e}");
}
