//! The multistage EKF: convergence stage by stage, missing readings, outliers, limits, symmetry.

use continuum_nav_core::estimation::{EkfSettings, MultistageEkf};
use continuum_nav_core::Robot;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn readings(r: &Robot, q: &[f64], noise: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let n = Normal::new(0.0, noise).unwrap();
    r.tips(q).unwrap().iter().flat_map(|p| p.iter().map(|v| v + n.sample(rng)).collect::<Vec<_>>()).collect()
}

fn bent() -> Vec<f64> {
    vec![-0.006, 0.003, 0.003, 0.002, -0.004, 0.002, 0.003, 0.001, -0.004]
}

#[test]
fn stages_join_one_by_one_and_converge() {
    let r = Robot::default_robot();
    let s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    let mut ekf = MultistageEkf::new(r.clone(), s, &[0.0; 9]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    let q = bent();
    let mut seen = vec![];
    for _ in 0..400 {
        let y = readings(&r, &q, 1e-3, &mut rng);
        ekf.step(&[0.0; 9], &y).unwrap();
        if seen.last() != Some(&ekf.active_segments()) {
            seen.push(ekf.active_segments());
        }
    }
    assert_eq!(seen, vec![1, 2, 3]);
    assert!(ekf.ready());
    let est = r.tips(ekf.state()).unwrap();
    let tru = r.tips(&q).unwrap();
    for (a, b) in est.iter().zip(&tru) {
        assert!((a - b).norm() < 1e-3, "{}", (a - b).norm());
    }
    // Covariance symmetric positive definite.
    let p = ekf.covariance();
    assert!((p - p.transpose()).amax() < 1e-18);
    assert!(p.clone().cholesky().is_some());
}

#[test]
fn missing_readings_only_predict() {
    let r = Robot::default_robot();
    let s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    let mut ekf = MultistageEkf::new(r.clone(), s, &[0.0; 9]).unwrap();
    let y = vec![f64::NAN; 9];
    let u = vec![0.001; 9];
    let p0 = ekf.covariance()[(0, 0)];
    ekf.step(&u, &y).unwrap();
    for v in ekf.state() {
        assert!((v - 1e-5).abs() < 1e-18);
    }
    assert!((ekf.covariance()[(0, 0)] - (p0 + 1e-10)).abs() < 1e-20);
    assert!(ekf.state().iter().all(|v| v.is_finite()));
}

#[test]
fn bad_inputs_leave_the_filter_unchanged() {
    let r = Robot::default_robot();
    let s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    let mut ekf = MultistageEkf::new(r, s, &[0.0; 9]).unwrap();
    let before = ekf.state().to_vec();
    let mut u = vec![0.0; 9];
    u[2] = f64::NAN;
    let e = ekf.step(&u, &[0.0; 9]).unwrap_err().to_string();
    assert!(e.starts_with("u:"), "{e}");
    assert!(ekf.step(&[0.0; 8], &[0.0; 9]).unwrap_err().to_string().starts_with("u:"));
    assert!(ekf.step(&[0.0; 9], &[f64::INFINITY; 9]).unwrap_err().to_string().starts_with("y:"));
    assert_eq!(ekf.state(), &before[..]);
    assert_eq!(ekf.steps(), 0);
}

#[test]
fn outliers_are_gated() {
    let r = Robot::default_robot();
    let mut s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    s.all_segments = true;
    let q = bent();
    let mut ekf = MultistageEkf::new(r.clone(), s, &q).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    // Nothing is gated before the tips are acquired (Acquisition::Reacquire): outliers from then on.
    for _ in 0..100 {
        ekf.step(&[0.0; 9], &readings(&r, &q, 1e-3, &mut rng)).unwrap();
    }
    assert!(ekf.ready() && ekf.acquired().iter().all(|a| *a) && ekf.rejected() == 0);
    for k in 0..300 {
        let mut y = readings(&r, &q, 1e-3, &mut rng);
        if k % 10 == 5 {
            y[6] += 0.05; // a 5 cm outlier on the tip sensor
        }
        ekf.step(&[0.0; 9], &y).unwrap();
    }
    assert_eq!(ekf.rejected(), 30);
    let err = (r.tips(ekf.state()).unwrap()[2] - r.tips(&q).unwrap()[2]).norm();
    assert!(err < 1e-3, "{err}");
}

#[test]
fn estimate_respects_tendon_limits() {
    let r = Robot::default_robot();
    let s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    let mut ekf = MultistageEkf::new(r.clone(), s, &[0.0; 9]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    // Readings of an impossible, over-bent pose: the estimate must stay within limits.
    let q = vec![-0.03, 0.015, 0.015, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let wide = Robot::new(vec![continuum_nav_core::Segment { tendon_min: -0.05, tendon_max: 0.05, ..r.segments()[0] }; 3]).unwrap();
    for _ in 0..200 {
        let y = readings(&wide, &q, 1e-3, &mut rng);
        ekf.step(&[0.0; 9], &y).unwrap();
        for (v, seg) in ekf.state().chunks(3).zip(r.segments()) {
            assert!(v.iter().all(|x| *x >= seg.tendon_min && *x <= seg.tendon_max));
        }
    }
}
