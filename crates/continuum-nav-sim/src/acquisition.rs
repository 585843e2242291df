//! Acquisition trials of the multistage EKF: a robot held still (or swinging its tendons about a
//! pose) under noisy tip sensors, the filter started from its own initial estimate, run in Rust
//! so that the estimator table (benches/estimator_table.py) never loops per tick in Python.

use continuum_nav_core::estimation::MultistageEkf;
use continuum_nav_core::{Error, Result};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

fn invalid(name: &str, expected: impl Into<String>, got: impl std::fmt::Display) -> Error {
    Error::InvalidArgument { name: name.into(), expected: expected.into(), got: got.to_string() }
}

/// What one trial does to the robot and its sensors.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialSpec {
    /// Ticks of the filter's dt.
    pub steps: usize,
    /// Tip sensor standard deviation per coordinate \[m\].
    pub noise: f64,
    /// Tendon j swings as `center_j + amplitude sin(2 pi t / period + 2 pi j / 3N)` \[m\];
    /// 0: held still at the center.
    pub amplitude: f64,
    /// \[s\].
    pub period: f64,
}

impl Default for TrialSpec {
    fn default() -> Self {
        TrialSpec { steps: 1000, noise: 1e-3, amplitude: 0.0, period: 4.0 }
    }
}

/// How one trial ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialOutcome {
    /// Worst tip distance between the final estimate and the truth \[m\].
    pub final_tip_error: f64,
    /// First step count at which the filter was ready (None: never).
    pub first_ready_step: Option<usize>,
    pub ready_at_end: bool,
    /// Re-initialisations after lockouts.
    pub reinits: usize,
    /// Readings rejected by the gate.
    pub rejected: usize,
}

impl TrialSpec {
    /// Checks the values and that every tendon of `center` stays within its limits.
    pub fn validate(&self, ekf: &MultistageEkf, center: &[f64]) -> Result<()> {
        if self.steps == 0 || self.steps > 10_000_000 {
            return Err(invalid("steps", "a tick count in [1, 1e7]", self.steps));
        }
        if !(self.noise.is_finite() && self.noise >= 0.0) {
            return Err(invalid("noise", "a non-negative finite sigma [m]", self.noise));
        }
        if !(self.amplitude.is_finite() && self.amplitude >= 0.0) {
            return Err(invalid("amplitude", "a non-negative finite amplitude [m]", self.amplitude));
        }
        if !(self.period.is_finite() && self.period > 0.0) {
            return Err(invalid("period", "a positive finite period [s]", self.period));
        }
        let robot = ekf.robot();
        robot.check_q("center", center)?;
        for (i, seg) in robot.segments().iter().enumerate() {
            for (j, v) in center[3 * i..3 * i + 3].iter().enumerate() {
                if v - self.amplitude < seg.tendon_min || v + self.amplitude > seg.tendon_max {
                    return Err(invalid(
                        "center",
                        format!("tendon deviations within the limits by the amplitude {} m", self.amplitude),
                        format!("{v} at index {}", 3 * i + j),
                    ));
                }
            }
        }
        Ok(())
    }
}

/// Runs a copy of `prototype` (its settings and current estimate) against a robot at `center`
/// (3N tendon deviations \[m\]) with tip noise from `seed`. The rate fed to the filter is the
/// truth's exact per-tick displacement over dt.
pub fn acquisition_trial(prototype: &MultistageEkf, center: &[f64], seed: u64, spec: &TrialSpec) -> Result<TrialOutcome> {
    spec.validate(prototype, center)?;
    let mut ekf = prototype.clone();
    let robot = prototype.robot().clone();
    let n3 = robot.n_tendons();
    let dt = prototype.settings().dt;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let noise = Normal::new(0.0, spec.noise).map_err(|_| invalid("noise", "a valid sigma", spec.noise))?;
    let w = 2.0 * std::f64::consts::PI / spec.period;
    let truth = |k: usize| -> Vec<f64> {
        let t = k as f64 * dt;
        (0..n3).map(|j| center[j] + spec.amplitude * (w * t + 2.0 * std::f64::consts::PI * j as f64 / n3 as f64).sin()).collect()
    };
    let mut prev = truth(0);
    let mut q = prev.clone();
    let mut first_ready = None;
    for k in 0..spec.steps {
        q = truth(k);
        let u: Vec<f64> = q.iter().zip(&prev).map(|(a, b)| (a - b) / dt).collect();
        let y: Vec<f64> = robot.tips(&q)?.iter().flat_map(|p| p.iter().map(|v| v + noise.sample(&mut rng)).collect::<Vec<_>>()).collect();
        ekf.step(&u, &y)?;
        if first_ready.is_none() && ekf.ready() {
            first_ready = Some(ekf.steps());
        }
        prev.clone_from(&q);
    }
    let est = robot.tips(ekf.state())?;
    let tru = robot.tips(&q)?;
    let final_tip_error = est.iter().zip(&tru).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    Ok(TrialOutcome { final_tip_error, first_ready_step: first_ready, ready_at_end: ekf.ready(), reinits: ekf.health().reinits(), rejected: ekf.rejected() })
}

#[cfg(test)]
mod tests {
    use super::*;
    use continuum_nav_core::estimation::EkfSettings;
    use continuum_nav_core::Robot;

    #[test]
    fn a_still_trial_converges_and_bad_specs_are_named() {
        let ekf = MultistageEkf::new(Robot::default_robot(), EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3), &[0.0; 9]).unwrap();
        let c = [0.006, -0.003, -0.003, 0.002, 0.004, -0.006, -0.004, 0.002, 0.002];
        let o = acquisition_trial(&ekf, &c, 1, &TrialSpec { steps: 500, ..Default::default() }).unwrap();
        assert!(o.final_tip_error < 2e-3 && o.ready_at_end && o.first_ready_step.is_some(), "{o:?}");
        // The same seed, the same outcome; the prototype is not advanced.
        assert_eq!(o, acquisition_trial(&ekf, &c, 1, &TrialSpec { steps: 500, ..Default::default() }).unwrap());
        assert_eq!(ekf.steps(), 0);
        let moving = TrialSpec { amplitude: 0.004, ..Default::default() };
        let o = acquisition_trial(&ekf, &c, 2, &moving).unwrap();
        assert!(o.final_tip_error < 3e-3, "{o:?}");
        let e = acquisition_trial(&ekf, &[0.014; 9], 0, &moving).unwrap_err().to_string();
        assert!(e.starts_with("center: expected tendon deviations within the limits"), "{e}");
        let e = acquisition_trial(&ekf, &c, 0, &TrialSpec { period: 0.0, ..Default::default() }).unwrap_err().to_string();
        assert!(e.starts_with("period: expected"), "{e}");
    }
}
