//! Validation of the core's constructed types (issue 14): bounded geometry, the model's domain of
//! tendon states, bounded gains and coordinates. Every rejection names the argument.

use continuum_nav_core::{Navigator, NavigatorConfig, Obstacles, Robot, Segment};
use nalgebra::Vector3;

fn err<T: std::fmt::Debug>(r: continuum_nav_core::Result<T>) -> String {
    r.unwrap_err().to_string()
}

#[test]
fn subnormal_and_absurd_geometry_is_rejected() {
    assert!(err(Robot::uniform(3, 0.1, 5e-324, 0.012)).starts_with("segments[0].tendon_offset: expected at least 1e-6 m, got 5e-324"));
    assert!(err(Robot::uniform(3, 1e-9, 1e-7, 0.0)).starts_with("segments[0].length: expected at least 1e-4 m"));
    assert!(err(Robot::uniform(3, 1e3, 0.01, 0.0)).starts_with("segments[0].length: expected at most 1e2"));
    assert!(err(Robot::uniform(3, 0.1, 0.01, 1e3)).starts_with("segments[0].radius: expected at most 1e2"));
    let s = Segment { tendon_max: 0.2, ..Segment::new(0.1, 0.01, 0.01) };
    assert!(err(Robot::new(vec![s])).starts_with("segments[0].tendon_max: expected at most length"));
    assert!(err(Robot::uniform(101, 0.1, 0.01, 0.01)).starts_with("segments: expected at most 100"));
    // The smallest allowed offset still gives finite poses over the whole domain.
    let r = Robot::uniform(2, 1e-4, 1e-6, 0.0).unwrap();
    let q = [1e-4, -0.99e-4, 0.0, -0.99e-4, 1e-4, 0.5e-4];
    let p = r.pose(&q, 2.0).unwrap();
    assert!(p.p.iter().chain(p.r.iter()).all(|v| v.is_finite()));
    assert!(r.jacobian(&q, 1.5).unwrap().iter().all(|v| v.is_finite()));
}

#[test]
fn tendon_states_outside_the_model_domain_are_rejected() {
    let r = Robot::default_robot();
    let e = err(r.tips(&[1e300, -1e300, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]));
    assert!(e.starts_with("q: expected tendon deviations within (-length, length]") && e.contains("1e300 at index 0"), "{e}");
    assert!(r.tips(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).is_ok());
    assert!(r.tips(&[-0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]).is_err());
    // A configuration that maps outside the domain is rejected, not returned as inf.
    let c = continuum_nav_core::Config { kappa: 1e300, phi: 0.0, s: 0.1 };
    assert!(err(r.tendons(&[c; 3])).starts_with("config: expected a configuration"));
}

#[test]
fn absurd_goals_gains_and_obstacles_are_rejected() {
    let r = Robot::default_robot();
    let e = err(Navigator::new(r.clone(), NavigatorConfig::default(), Vector3::new(1e308, 0.0, 0.25), 0.01));
    assert!(e.starts_with("goal: expected coordinates within +-1e6, got 1e308 at index 0"), "{e}");
    let e = err(Navigator::new(r.clone(), NavigatorConfig { eta: 1e300, ..Default::default() }, Vector3::new(0.0, 0.0, 0.25), 0.01));
    assert!(e.starts_with("eta: expected at most 1e6"), "{e}");
    // Still a positive-number error below zero, as before.
    let e = err(Navigator::new(r, NavigatorConfig { gain: -1.0, ..Default::default() }, Vector3::new(0.0, 0.0, 0.25), 0.01));
    assert_eq!(e, "gain: expected a non-negative finite number, got -1");
    assert!(err(Obstacles::from_rows(&[0.0, 0.0, 1e7, 0.01], &[])).starts_with("spheres: expected coordinates within +-1e6"));
    assert!(err(Obstacles::from_rows(&[], &[0.0, f64::NAN, 0.0])).starts_with("points: expected finite numbers"));
}
