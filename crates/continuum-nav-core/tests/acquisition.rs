//! Acquisition of the multistage EKF from a straight initial estimate of a strongly bent robot:
//! the outlier gate must not lock the filter out while its estimate has not converged, a lockout
//! must not re-initialise into the same trap, and clamping to the tendon limits must leave the
//! covariance consistent with the estimate.

use continuum_nav_core::estimation::{EkfSettings, MultistageEkf};
use continuum_nav_core::Robot;
use proptest::prelude::*;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn readings(r: &Robot, q: &[f64], noise: f64, rng: &mut ChaCha8Rng) -> Vec<f64> {
    let n = Normal::new(0.0, noise).unwrap();
    r.tips(q).unwrap().iter().flat_map(|p| p.iter().map(|v| v + n.sample(rng)).collect::<Vec<_>>()).collect()
}

/// Worst tip distance between the estimate and the truth \[m\].
fn tip_error(r: &Robot, x: &[f64], q: &[f64]) -> f64 {
    r.tips(x).unwrap().iter().zip(r.tips(q).unwrap().iter()).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max)
}

/// The defaults: dt 10 ms, measurement noise 1e-6 m^2, the default gate.
fn defaults(all_segments: bool) -> EkfSettings {
    let mut s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    s.all_segments = all_segments;
    s
}

/// The robot held still at `q`, `steps` ticks of 1 mm tip noise from a straight estimate.
fn still_run(settings: EkfSettings, q: &[f64], seed: u64, steps: usize) -> MultistageEkf {
    let r = Robot::default_robot();
    let mut ekf = MultistageEkf::new(r.clone(), settings, &[0.0; 9]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    for _ in 0..steps {
        let y = readings(&r, q, 1e-3, &mut rng);
        ekf.step(&[0.0; 9], &y).unwrap();
    }
    ekf
}

/// Tendon deviations within +-14 mm (the limits are +-15 mm).
fn bent_pose() -> impl Strategy<Value = Vec<f64>> {
    proptest::collection::vec(-0.014..0.014f64, 9)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// With the old gate (rejecting the truth against the unconverged straight estimate, lockouts
    /// re-initialising into the same trap) about 1 pose in 8 ended centimetres off.
    #[test]
    fn multistage_acquires_every_bent_pose(q in bent_pose(), seed in 0u64..1000) {
        let ekf = still_run(defaults(false), &q, seed, 800);
        let e = tip_error(ekf.robot(), ekf.state(), &q);
        prop_assert!(e < 5e-3, "tip error {e} m, ready {}", ekf.ready());
        prop_assert!(ekf.ready());
    }

    #[test]
    fn plain_ekf_acquires_every_bent_pose(q in bent_pose(), seed in 0u64..1000) {
        let ekf = still_run(defaults(true), &q, seed, 800);
        let e = tip_error(ekf.robot(), ekf.state(), &q);
        prop_assert!(e < 5e-3, "tip error {e} m, ready {}", ekf.ready());
    }
}

/// A pose on which the old filter was locked out from the first reading (every reading of tip 1
/// rejected against the straight estimate, every lockout re-initialising the same covariance
/// around the same estimate): it never moved.
#[test]
fn a_pose_the_old_gate_locked_out_is_acquired() {
    let q = [0.006297, -0.01303857, 0.01348528, -0.01376211, -0.00658107, 0.01168508, -0.01174914, 0.00993204, -0.00994903];
    for seed in 0..4 {
        let ekf = still_run(defaults(false), &q, seed, 600);
        assert!(ekf.ready(), "seed {seed}");
        assert!(tip_error(ekf.robot(), ekf.state(), &q) < 2e-3, "seed {seed}");
        assert!(ekf.health().reinits() == 0, "seed {seed}: {} re-initialisations", ekf.health().reinits());
    }
}

/// Converged on one pose, the robot jumps to a far one (the readings no longer fit the estimate):
/// the gate rejects them, the lockout starts a fresh multistage pass from the readings, and the
/// filter converges on the new pose.
#[test]
fn a_lockout_starts_a_fresh_pass_that_converges() {
    let r = Robot::default_robot();
    let a = [0.004, -0.002, -0.002, 0.001, 0.003, -0.004, -0.003, 0.002, 0.001];
    let b = [-0.012, 0.013, 0.001, 0.011, -0.013, 0.004, 0.012, -0.006, -0.011];
    let mut ekf = MultistageEkf::new(r.clone(), defaults(false), &[0.0; 9]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..400 {
        ekf.step(&[0.0; 9], &readings(&r, &a, 1e-3, &mut rng)).unwrap();
    }
    assert!(ekf.ready() && tip_error(&r, ekf.state(), &a) < 2e-3);
    let mut fresh = false;
    for _ in 0..800 {
        ekf.step(&[0.0; 9], &readings(&r, &b, 1e-3, &mut rng)).unwrap();
        fresh |= ekf.active_segments() == 1;
    }
    assert!(ekf.health().reinits() >= 1, "no lockout");
    assert!(fresh, "the re-initialisation kept every segment in");
    assert!(ekf.ready(), "not ready again");
    let e = tip_error(&r, ekf.state(), &b);
    assert!(e < 2e-3, "tip error {e} m after the jump");
}

/// When the clamp moves an acquired segment's estimate by d (the update pushed it past a tendon
/// limit), the covariance grows by d d^T: the estimate did not take the correction the covariance
/// was shrunk for. Before that tick a filter without the clamp runs in lockstep.
#[test]
fn clamping_an_acquired_segment_widens_the_covariance_by_the_clamped_shift() {
    let tight = Robot::default_robot();
    let wide = Robot::new(vec![continuum_nav_core::Segment { tendon_min: -0.04, tendon_max: 0.04, ..tight.segments()[0] }; 3]).unwrap();
    // Every segment extended by 13 mm (within the +-15 mm limits) until acquired, then the first
    // by 15.8 mm, past them (close enough for the gate to pass the readings).
    let inside = [0.013; 9];
    let past = [0.0158, 0.0158, 0.0158, 0.013, 0.013, 0.013, 0.013, 0.013, 0.013];
    let mut s = defaults(false);
    // The truth's jump past the limits with no command is what a biased first sensor looks like
    // to fault isolation, which would exclude that sensor: this test is about the clamp alone.
    s.health.isolate = false;
    let mut clamped = MultistageEkf::new(tight.clone(), s.clone(), &[0.0; 9]).unwrap();
    s.clamp = false;
    let mut free = MultistageEkf::new(tight, s, &[0.0; 9]).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for k in 0..3000 {
        let y = readings(&wide, if k < 600 { &inside } else { &past }, 1e-3, &mut rng);
        let before = clamped.clone();
        clamped.step(&[0.0; 9], &y).unwrap();
        free.step(&[0.0; 9], &y).unwrap();
        if k == 599 {
            assert!(clamped.ready() && clamped.acquired().iter().all(|a| *a), "not acquired");
        }
        let d: Vec<f64> = clamped.state().iter().zip(free.state()).map(|(c, f)| c - f).collect();
        if d.iter().all(|v| *v == 0.0) {
            assert_eq!(clamped.covariance(), free.covariance(), "tick {k}");
            continue;
        }
        assert!(k >= 600, "clamped at tick {k}, before the truth left the limits");
        assert!(before.acquired().iter().all(|a| *a), "tick {k}: {} re-initialisations", clamped.health().reinits());
        for i in 0..9 {
            for j in 0..9 {
                let want = free.covariance()[(i, j)] + d[i] * d[j];
                assert!((clamped.covariance()[(i, j)] - want).abs() <= 1e-12 * want.abs().max(1e-15), "P[{i},{j}]");
            }
        }
        assert!(clamped.covariance().clone().cholesky().is_some());
        return;
    }
    panic!("the estimate never reached the limit");
}
