//! Settings of the multistage EKF: the scalar [`EstimatorConfig`] of a scenario's `[estimator]`
//! table and the matrix form [`EkfSettings`] the filter runs on. Both validate themselves.

use nalgebra::DMatrix;

use super::health::HealthConfig;
use crate::error::{check_at_most, check_finite, check_positive, invalid, Result};

/// How a segment that joins the estimate is initialised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum InitState {
    /// The closed-form single arc through its measured tip, from the estimated base frame.
    #[default]
    Arc,
    /// Straight, nominal length (whatever the initial estimate says for it).
    Straight,
}

impl InitState {
    pub fn parse(s: &str) -> Result<InitState> {
        match s {
            "arc" => Ok(InitState::Arc),
            "straight" => Ok(InitState::Straight),
            other => Err(invalid("init_state", "\"arc\" or \"straight\"", format!("{other:?}"))),
        }
    }
}

/// How the outlier gate treats a filter that has not converged yet, and what a lockout does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum Acquisition {
    /// A tip's readings are gated only once the estimate of its segments has met the threshold
    /// (the stage switch of Algorithm 1); a lockout starts a fresh multistage pass from the current
    /// readings (segment by segment, each on the arc through its measured tip); clamping the
    /// estimate to the tendon limits by d widens the covariance by d d^T.
    #[default]
    Reacquire,
    /// The behaviour before: every reading gated from the first tick, a lockout re-initialises
    /// only the covariance, the clamp leaves the covariance alone (locks itself out from a
    /// straight estimate of a strongly bent robot; kept to compare).
    Gated,
}

impl Acquisition {
    pub fn parse(s: &str) -> Result<Acquisition> {
        match s {
            "reacquire" => Ok(Acquisition::Reacquire),
            "gated" => Ok(Acquisition::Gated),
            other => Err(invalid("acquisition", "\"reacquire\" or \"gated\"", format!("{other:?}"))),
        }
    }
}

/// Measurement noise variance per coordinate \[m^2\] of a filter built without a sensor model
/// (1 mm standard deviation, the simulated tip sensor's default).
pub const DEFAULT_MEASUREMENT_NOISE: f64 = 1e-6;

/// The estimator's scalar settings (the `[estimator]` table of a scenario file).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(deny_unknown_fields, default))]
pub struct EstimatorConfig {
    /// Process noise variance per tendon per tick \[m^2\].
    pub process_noise: f64,
    /// Measurement noise variance per coordinate \[m^2\]; `None`: the tip sensor's noise squared.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub measurement_noise: Option<f64>,
    /// Tip-error threshold delta of Algorithm 1 \[m\].
    pub threshold: f64,
    /// Initial variance of a joining segment's tendon states \[m^2\].
    pub initial_covariance: f64,
    pub init_state: InitState,
    /// Innovations whose normalised squared size exceeds this are rejected (chi-square gate);
    /// 0 disables the gate.
    pub outlier_gate: f64,
    /// When the gate applies and what a lockout does (see [`Acquisition`]).
    pub acquisition: Acquisition,
    /// Weight of the previous value in the exponentially smoothed tip error.
    pub error_smoothing: f64,
    /// Every segment active from the first step (the plain EKF).
    pub all_segments: bool,
    /// The health monitor's settings (`[estimator.health]`).
    pub health: HealthConfig,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            process_noise: 1e-10,
            measurement_noise: None,
            threshold: 2e-3,
            initial_covariance: 1e-4,
            init_state: InitState::Arc,
            outlier_gate: 30.0,
            acquisition: Acquisition::Reacquire,
            error_smoothing: 0.95,
            all_segments: false,
            health: HealthConfig::default(),
        }
    }
}

fn check_scalars(threshold: f64, initial_covariance: f64, outlier_gate: f64, error_smoothing: f64) -> Result<()> {
    check_positive("threshold", threshold)?;
    check_positive("initial_covariance", initial_covariance)?;
    if !(outlier_gate.is_finite() && outlier_gate >= 0.0) {
        return Err(invalid("outlier_gate", "a non-negative finite number (0 disables)", outlier_gate));
    }
    // A gate is a scale like any other: at most MAX_SCALE (docs/scenario-format.md).
    check_at_most("outlier_gate", outlier_gate, crate::error::MAX_SCALE)?;
    if !(error_smoothing.is_finite() && (0.0..1.0).contains(&error_smoothing)) {
        return Err(invalid("error_smoothing", "a number in [0, 1)", error_smoothing));
    }
    Ok(())
}

impl EstimatorConfig {
    /// Checks every value; the error names the key (as in the `[estimator]` table).
    pub fn validate(&self) -> Result<()> {
        check_positive("process_noise", self.process_noise)?;
        if let Some(r) = self.measurement_noise {
            check_positive("measurement_noise", r)?;
        }
        check_scalars(self.threshold, self.initial_covariance, self.outlier_gate, self.error_smoothing)?;
        self.health.validate()
    }

    /// The filter settings for `n_tendons` states at tick `dt`; `sensor_variance` is used when
    /// `measurement_noise` is not set.
    pub fn settings(&self, n_tendons: usize, dt: f64, sensor_variance: f64) -> EkfSettings {
        let r = self.measurement_noise.unwrap_or(sensor_variance);
        let mut s = EkfSettings::new(n_tendons, dt, self.process_noise, r, self.threshold);
        s.initial_covariance = self.initial_covariance;
        s.init_state = self.init_state;
        s.outlier_gate = self.outlier_gate;
        s.acquisition = self.acquisition;
        s.error_smoothing = self.error_smoothing;
        s.all_segments = self.all_segments;
        s.health = self.health.clone();
        s
    }
}

/// Settings of the multistage EKF.
#[derive(Debug, Clone)]
pub struct EkfSettings {
    pub dt: f64,
    /// Process noise covariance Q (3N x 3N) \[m^2\].
    pub process_noise: DMatrix<f64>,
    /// Measurement noise covariance R (3N x 3N; tip i occupies rows 3i..3i+3) \[m^2\].
    pub measurement_noise: DMatrix<f64>,
    /// Threshold delta on the smoothed tip error \[m\].
    pub threshold: f64,
    /// Initial variance of a joining segment's tendon states \[m^2\].
    pub initial_covariance: f64,
    pub init_state: InitState,
    /// Chi-square gate on each sensor's normalised innovation squared (3 dof); 0 disables.
    pub outlier_gate: f64,
    /// When the gate applies and what a lockout does.
    pub acquisition: Acquisition,
    /// Weight of the previous value in the exponentially smoothed tip residuals.
    pub error_smoothing: f64,
    /// Start with every segment active (the plain EKF).
    pub all_segments: bool,
    /// Keep the estimate within the tendon limits.
    pub clamp: bool,
    /// The health monitor's settings.
    pub health: HealthConfig,
}

impl EkfSettings {
    /// Scalar-variance settings with the defaults of [`EstimatorConfig`].
    pub fn new(n_tendons: usize, dt: f64, q: f64, r: f64, threshold: f64) -> Self {
        let d = EstimatorConfig::default();
        EkfSettings {
            dt,
            process_noise: DMatrix::identity(n_tendons, n_tendons) * q,
            measurement_noise: DMatrix::identity(n_tendons, n_tendons) * r,
            threshold,
            initial_covariance: d.initial_covariance,
            init_state: d.init_state,
            outlier_gate: d.outlier_gate,
            acquisition: d.acquisition,
            error_smoothing: d.error_smoothing,
            all_segments: d.all_segments,
            clamp: true,
            health: d.health,
        }
    }

    /// Checks every value for a filter of `n_tendons` states.
    pub fn validate(&self, n_tendons: usize) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(invalid("dt", "a positive finite tick length [s]", self.dt));
        }
        check_spd("process_noise", &self.process_noise, n_tendons)?;
        check_spd("measurement_noise", &self.measurement_noise, n_tendons)?;
        check_scalars(self.threshold, self.initial_covariance, self.outlier_gate, self.error_smoothing)?;
        self.health.validate()
    }
}

fn check_spd(name: &str, m: &DMatrix<f64>, n: usize) -> Result<()> {
    if m.nrows() != n || m.ncols() != n {
        return Err(invalid(name, format!("a scalar, {n} diagonal values or a {n}x{n} matrix"), format!("{}x{}", m.nrows(), m.ncols())));
    }
    check_finite(name, m.as_slice())?;
    // Variances above 1e6 m^2 mean nothing for tendons and would overflow P + Q.
    check_at_most(name, m.amax(), crate::error::MAX_SCALE)?;
    if (m - m.transpose()).amax() > 1e-12 * m.amax().max(1e-300) {
        return Err(invalid(name, "a symmetric matrix", "an asymmetric one"));
    }
    if m.clone().cholesky().is_none() {
        return Err(invalid(name, "a positive definite covariance", "a matrix that is not"));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_values_are_named() {
        EstimatorConfig::default().validate().unwrap();
        let e = EstimatorConfig { threshold: -1.0, ..Default::default() }.validate().unwrap_err().to_string();
        assert!(e.starts_with("threshold: expected"), "{e}");
        let e = EstimatorConfig { measurement_noise: Some(0.0), ..Default::default() }.validate().unwrap_err().to_string();
        assert!(e.starts_with("measurement_noise: expected"), "{e}");
        let e = EkfSettings::new(9, 0.01, 1e-10, -1e-6, 2e-3).validate(9).unwrap_err().to_string();
        assert!(e.starts_with("measurement_noise: expected a positive definite"), "{e}");
        assert!(InitState::parse("bent").unwrap_err().to_string().starts_with("init_state: expected"));
        assert!(Acquisition::parse("lax").unwrap_err().to_string().starts_with("acquisition: expected"));
        assert_eq!(Acquisition::parse("gated").unwrap(), Acquisition::Gated);
    }
}
