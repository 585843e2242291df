//! Faults in the closed loop: the health monitor flags what it should and nothing in a
//! fault-free run, readiness survives outliers, and safe mode is what keeps the body clear while
//! the estimate cannot be trusted.

use continuum_nav_sim::{simulate, Scenario};

/// The robot bends toward a goal beside it; no obstacle.
const FREE: &str = "duration = 5.0\n[[goals]]\nposition = [0.08, 0.0, 0.24]\n";

fn health(sc: &Scenario) -> [usize; 6] {
    let m = simulate(sc, None, Some(3)).unwrap().metrics;
    [m.health_rejecting, m.health_inconsistent, m.health_stuck_sensor, m.health_biased_sensor, m.health_actuator, m.health_lockout]
}

#[test]
fn a_fault_free_run_raises_no_flag_and_each_sensor_fault_raises_its_own() {
    let free = Scenario::from_toml(FREE).unwrap();
    assert_eq!(health(&free), [0; 6]);
    let stuck = Scenario::from_toml(&format!("{FREE}[faults]\nstuck_sensor = {{ tip = 2, start = 1.5 }}\n")).unwrap();
    assert!(health(&stuck)[2] > 0, "stuck_sensor: {:?}", health(&stuck));
    let biased = Scenario::from_toml(&format!("{FREE}[faults]\nbiased_sensor = {{ tip = 2, vector = [0.005, 0.0, 0.0], start = 1.5 }}\n")).unwrap();
    assert!(health(&biased)[3] > 0, "biased_sensor: {:?}", health(&biased));
}

#[test]
fn outliers_no_longer_keep_the_estimator_unready() {
    // Readiness is judged on the accepted readings: 30 % outliers still converge.
    let sc = Scenario::from_toml(&format!("{}[sensor]\noutlier_rate = 0.3\n", FREE.replace("duration = 5.0", "duration = 10.0"))).unwrap();
    let r = simulate(&sc, None, Some(1)).unwrap();
    assert!(r.metrics.ready_time.is_some() && r.metrics.rejected_readings > 0, "{:?}", r.metrics.ready_time);
    // The tip starts 0.1 m from the goal; an estimator that never became ready would leave it there.
    assert!(r.metrics.final_tip_error < 0.02, "tip error {}", r.metrics.final_tip_error);
}

/// A sphere driven at the body and stopping on its axis, while every tip reading is missing
/// (the estimator never becomes ready).
const BLIND: &str = "duration = 8.0\n[sensor]\ndropout = 1.0\n[[goals]]\nposition = [0.0, 0.0, 0.3]\n[[obstacles]]\ncenter = [0.09, 0.0, 0.2]\nradius = 0.015\nwaypoints = [[0.0, 0.0, 0.2]]\nspeed = 0.01\npath = \"once\"\n";

#[test]
fn safe_mode_keeps_the_blind_body_clear_of_an_approaching_sphere() {
    let on = simulate(&Scenario::from_toml(BLIND).unwrap(), None, Some(2)).unwrap();
    let off = simulate(&Scenario::from_toml(&format!("{BLIND}[navigator]\nsafe_mode = false\n")).unwrap(), None, Some(2)).unwrap();
    assert!(on.metrics.ready_time.is_none() && off.metrics.ready_time.is_none());
    assert!(!on.metrics.collided && on.metrics.min_clearance > 0.0, "safe mode: {}", on.metrics.min_clearance);
    assert!(on.metrics.retreat_ticks > 0 && on.metrics.hold_ticks > 0);
    assert!(off.metrics.collided, "without safe mode: {}", off.metrics.min_clearance);
    assert_eq!(off.metrics.retreat_ticks, 0);
    // Holding is exactly still while nothing is near: the first ticks command nothing.
    assert!(on.arrays.commands[..9 * 50].iter().all(|v| *v == 0.0));
}
