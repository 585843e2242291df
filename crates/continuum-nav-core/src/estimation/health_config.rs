//! Settings of the estimator's health monitor ([`super::health`]), validated where they are
//! built, and the constants of its rules.

use crate::error::{check_non_negative, check_positive, invalid, Result};

/// Settings of the health monitor (the `[estimator.health]` table of a scenario file).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(deny_unknown_fields, default))]
pub struct HealthConfig {
    /// Run the monitor (the default). false: no statistic, flag, isolation, lockout,
    /// model-error adaptation or actuator model; the estimate is trusted once ready, as the
    /// chapter's estimator (Algorithm 1) has it.
    pub enabled: bool,
    /// Window of the statistics \[ticks\].
    pub window: usize,
    /// Largest rejected fraction of a sensor's readings over the window.
    pub rejected_rate: f64,
    /// Largest mean NIS of the accepted readings over the window (3 when consistent).
    pub nis_limit: f64,
    /// Threshold of the bias statistic (chi-square, 3 dof).
    pub bias_limit: f64,
    /// Identical readings in a row that mark a sensor as stuck.
    pub stuck_ticks: usize,
    /// Least commanded tendon motion over the window for the consistency check \[m\].
    pub min_motion: f64,
    /// Fraction of the commanded motion the estimate may miss before the actuator is flagged.
    pub consistency: f64,
    /// The missing motion must also exceed this many posterior standard deviations of the
    /// tendon's estimate.
    pub actuator_sigmas: f64,
    /// Rejected readings of one sensor in a row (none accepted) that count as a lockout.
    pub lockout_ticks: usize,
    /// Ticks a held flag (`stuck_sensor`, `biased_sensor`, `actuator`) stays raised after the
    /// last tick with its evidence.
    pub hold_ticks: usize,
    /// Isolate the faults it can name (docs/faults.md): a stuck tendon column is identified
    /// ([`super::isolation`]), latched and held fixed by the estimator's prediction and the
    /// navigator; a biased tip sensor is excluded from the update while its evidence lasts. The
    /// estimate stays trusted with these flags raised. false: every flag means safe mode.
    pub isolate: bool,
    /// Memory of the stuck-column statistics (exponential forgetting) \[ticks\].
    pub identify_window: usize,
    /// A column is stuck when its likelihood-ratio statistic exceeds this squared ...
    pub identify_sigmas: f64,
    /// ... and the fraction of its commanded motion missing lies within `[stuck_fraction,
    /// 1 / stuck_fraction]` (1: stuck, 0: follows).
    pub stuck_fraction: f64,
    /// Ticks in a row the same column must be named stuck.
    pub identify_ticks: usize,
    /// Largest factor on the process noise while the innovations show model error (module
    /// documentation); 1 disables the adaptation.
    pub noise_scale_max: f64,
    /// From when on a persistent mean under consistent innovations counts as model error
    /// ([`ModelErrorFrom`]): "auto" (default), "settled" or "ready".
    pub model_error_from: ModelErrorFrom,
    /// With `isolate`: identify an actuator model (lag time constant, rate cap; see
    /// [`super::actuator_model`]) from the innovations and predict with its rates once
    /// identified. Without a model identified the prediction is the commanded rates, as with
    /// false.
    pub identify_actuator: bool,
}

/// From when on the model-error test (module documentation) may act.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum ModelErrorFrom {
    /// "ready" where the scenario's plant is not the constant-curvature model (`[plant] model`),
    /// "settled" on it and wherever no plant is named (the ROS node, a bare estimator).
    #[default]
    Auto,
    /// Two windows after the estimate is ready: on the model's own plant its convergence leaves
    /// a mean before that, which is no model error (it is flagged `biased_sensor`).
    Settled,
    /// As soon as the estimate is ready: on a rod the lag shows within the first window (the
    /// trap family: from about 1 s after the start), long before two windows have passed.
    Ready,
}

impl ModelErrorFrom {
    /// `Auto` resolved for a plant that is (`true`) or is not the estimator's own model.
    pub fn resolved(self, plant_is_model: bool) -> ModelErrorFrom {
        match self {
            ModelErrorFrom::Auto if plant_is_model => ModelErrorFrom::Settled,
            ModelErrorFrom::Auto => ModelErrorFrom::Ready,
            m => m,
        }
    }
}

impl Default for HealthConfig {
    fn default() -> Self {
        HealthConfig {
            enabled: true,
            window: 200,
            rejected_rate: 0.5,
            nis_limit: 12.0,
            bias_limit: 25.0,
            stuck_ticks: 10,
            // The estimate of one tendon wanders up to ~3 mm over 2 s in fault-free runs (tip
            // noise 1 mm): a flag needs 0.6 * 8 = 4.8 mm of missing motion.
            min_motion: 8e-3,
            consistency: 0.6,
            actuator_sigmas: 3.0,
            lockout_ticks: 20,
            // 1 s at dt = 10 ms: half the window, so a flag does not flicker on a statistic
            // that hovers at its limit.
            hold_ticks: 100,
            isolate: true,
            // 0.5 s: a stuck tendon commanded at 10 mm/s is 5 mm off by then.
            identify_window: 50,
            identify_sigmas: 8.0,
            stuck_fraction: 0.6,
            identify_ticks: 10,
            // 1e-8 m^2 per tick over the default 1e-10: what the PyElastica rod needed held by
            // hand (docs/physics.md), now reached only while the innovations ask for it.
            noise_scale_max: 100.0,
            model_error_from: ModelErrorFrom::Auto,
            // Off by default: a Cosserat rod lags its commands too and the model identified there
            // changes the rod loop (tests/test_rod_loop.py's anti-windup case); docs/faults.md.
            identify_actuator: false,
        }
    }
}

/// The sensor-bias banks' statistic must exceed this many times `bias_limit` to name a sensor
/// (their chi-square has 3 dof, as the bias statistic's).
pub const BIAS_EVIDENCE: f64 = 4.0;

/// Least age \[ticks\] of an onset bank that may name a bias: a lone outlier fits an onset at
/// its tick as well as a bias does, and only the ticks after it tell them apart.
pub const ONSET_MIN_AGE: usize = 10;

/// Ticks of watch an onset needs before it \[ticks\]: an onset bank names a bias only where its
/// statistic exceeds by `bias_limit` every onset at least this many ticks earlier (the banks,
/// kept only while the estimate is ready, must reach that far back). A bias that starts at its
/// onset fits the earlier onsets badly (their signature has the filter absorb it before it was
/// there), while a mean the innovations had all along fits the earliest onsets best: a plain
/// EKF still converging on a moving robot (the estimator table's moving trials) gave
/// statistics that grew with the onset's age, the best at the oldest onsets, and was named a
/// bias without this test (tests/test_faults_isolation.py).
pub const ONSET_LEAD: usize = 10;

/// Longest window \[ticks\] (bounds the allocation).
pub const MAX_HEALTH_WINDOW: usize = 100_000;
/// Largest `noise_scale_max` (beyond it the filter would follow every reading's noise).
pub const MAX_NOISE_SCALE: f64 = 1e4;

impl HealthConfig {
    /// Checks every value; the error names the key (as in the `[estimator.health]` table).
    pub fn validate(&self) -> Result<()> {
        if !(2..=MAX_HEALTH_WINDOW).contains(&self.window) {
            return Err(invalid("health.window", format!("a tick count in [2, {MAX_HEALTH_WINDOW}]"), self.window));
        }
        if !(self.rejected_rate.is_finite() && (0.0..=1.0).contains(&self.rejected_rate)) {
            return Err(invalid("health.rejected_rate", "a fraction in [0, 1]", self.rejected_rate));
        }
        check_positive("health.nis_limit", self.nis_limit)?;
        check_positive("health.bias_limit", self.bias_limit)?;
        if !(2..=MAX_HEALTH_WINDOW).contains(&self.stuck_ticks) {
            return Err(invalid("health.stuck_ticks", format!("a tick count in [2, {MAX_HEALTH_WINDOW}]"), self.stuck_ticks));
        }
        check_non_negative("health.min_motion", self.min_motion)?;
        if !(self.consistency.is_finite() && self.consistency > 0.0 && self.consistency <= 1.0) {
            return Err(invalid("health.consistency", "a fraction in (0, 1]", self.consistency));
        }
        check_non_negative("health.actuator_sigmas", self.actuator_sigmas)?;
        if !(1..=MAX_HEALTH_WINDOW).contains(&self.lockout_ticks) {
            return Err(invalid("health.lockout_ticks", format!("a tick count in [1, {MAX_HEALTH_WINDOW}]"), self.lockout_ticks));
        }
        if !(1..=MAX_HEALTH_WINDOW).contains(&self.hold_ticks) {
            return Err(invalid("health.hold_ticks", format!("a tick count in [1, {MAX_HEALTH_WINDOW}]"), self.hold_ticks));
        }
        if !(3..=MAX_HEALTH_WINDOW).contains(&self.identify_window) {
            return Err(invalid("health.identify_window", format!("a tick count in [3, {MAX_HEALTH_WINDOW}]"), self.identify_window));
        }
        check_positive("health.identify_sigmas", self.identify_sigmas)?;
        if !(1..=MAX_HEALTH_WINDOW).contains(&self.identify_ticks) {
            return Err(invalid("health.identify_ticks", format!("a tick count in [1, {MAX_HEALTH_WINDOW}]"), self.identify_ticks));
        }
        if !(self.stuck_fraction.is_finite() && self.stuck_fraction > 0.0 && self.stuck_fraction <= 1.0) {
            return Err(invalid("health.stuck_fraction", "a fraction in (0, 1]", self.stuck_fraction));
        }
        if !(self.noise_scale_max.is_finite() && (1.0..=MAX_NOISE_SCALE).contains(&self.noise_scale_max)) {
            return Err(invalid("health.noise_scale_max", format!("a factor in [1, {MAX_NOISE_SCALE}] (1: no adaptation)"), self.noise_scale_max));
        }
        Ok(())
    }
}
