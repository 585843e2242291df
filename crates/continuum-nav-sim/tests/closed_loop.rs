//! The closed loop: determinism, metrics against the recorded arrays, metrics-only runs, and that
//! avoidance is what keeps the body clear.

use continuum_nav_core::Method;
use continuum_nav_sim::{run, simulate, RunOptions, Scenario};

/// A sphere in the way of the body while the tip bends toward the goal: without avoidance the
/// body hits it.
const SCENE: &str = "duration = 4.0\n[[goals]]\nposition = [0.08, 0.0, 0.22]\n[[obstacles]]\ncenter = [0.05, 0.02, 0.27]\nradius = 0.015\n";

#[test]
fn same_seed_same_run_and_metrics_match_the_arrays() {
    let sc = Scenario::from_toml(SCENE).unwrap();
    let a = simulate(&sc, Some(Method::Magnetic), Some(7)).unwrap();
    let b = simulate(&sc, Some(Method::Magnetic), Some(7)).unwrap();
    assert_eq!(a.arrays.q_true, b.arrays.q_true);
    assert_eq!(a.arrays.measurements.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), b.arrays.measurements.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    let m = &a.metrics;
    assert_eq!(m.ticks, a.arrays.t.len());
    assert_eq!(m.ticks, sc.n_ticks());
    let min = a.arrays.clearance.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(m.min_clearance, min);
    assert_eq!(m.collided, min < 0.0);
    assert_eq!(m.final_tip_error, *a.arrays.tip_error.last().unwrap());
    assert_eq!(a.scenario.seed, 7);
    assert_eq!(a.scenario.navigator.method, Method::Magnetic);
}

#[test]
fn metrics_only_runs_give_the_same_metrics() {
    let sc = Scenario::from_toml(SCENE).unwrap();
    let full = run(&sc, RunOptions { method: Some(Method::Electric), seed: Some(1), record: true }).unwrap();
    let lean = run(&sc, RunOptions { method: Some(Method::Electric), seed: Some(1), record: false }).unwrap();
    let strip = |m: &continuum_nav_sim::Metrics| {
        let mut m = m.clone();
        m.us_per_tick = 0.0;
        m.estimator_us_per_tick = 0.0;
        m.navigator_us_per_tick = 0.0;
        m
    };
    assert_eq!(strip(&full.metrics), strip(&lean.metrics));
    assert!(lean.arrays.t.is_empty() && lean.arrays.q_true.is_empty());
    assert_eq!(lean.arrays.clearance, full.arrays.clearance);
}

#[test]
fn avoidance_keeps_a_clearance_that_attraction_alone_loses() {
    let sc = Scenario::from_toml(SCENE).unwrap();
    let none = simulate(&sc, Some(Method::None), Some(0)).unwrap().metrics;
    assert!(none.collided, "the scene must need avoidance: {}", none.min_clearance);
    for m in [Method::Electric, Method::Magnetic] {
        let with = simulate(&sc, Some(m), Some(0)).unwrap().metrics;
        assert!(with.min_clearance > none.min_clearance + 0.002, "{}: {} vs none {}", m.name(), with.min_clearance, none.min_clearance);
        assert!(!with.collided, "{} collided", m.name());
    }
}
