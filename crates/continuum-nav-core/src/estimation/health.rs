//! The estimator's health monitor: statistics of the tip readings the multistage EKF accepted and
//! rejected, and of its estimate against the commanded rates, over a sliding window, with flags
//! for the faults they reveal.
//!
//! - `rejecting`: a tip sensor's rejected-reading rate over the window is above `rejected_rate`.
//! - `inconsistent`: the mean normalised innovation squared (NIS, 3 dof, expected 3) of the
//!   accepted readings over the window is above `nis_limit`.
//! - `stuck_sensor` (held): a tip sensor reported the same reading `stuck_ticks` ticks in a row
//!   while the tendons were commanded to move (a live sensor of a moving robot never repeats a
//!   reading exactly).
//! - `biased_sensor` (held): the whitened innovations of one sensor have a persistent mean:
//!   `|sum w|^2 / k` over the window's k accepted readings (chi-square with 3 dof for a white,
//!   unbiased sensor) above `bias_limit`, while the recent readings are not consistent (below).
//!   With `isolate`, also (and then the sensor is excluded at once) when the filter absorbed the
//!   bias before that mean grew ([`super::onsets::BiasOnsets`]): one sensor's bank for an
//!   onset at least [`ONSET_MIN_AGE`] ticks back has a statistic above [`BIAS_EVIDENCE`]
//!   `bias_limit`, above every other sensor's by `bias_limit` (the likelihood ratio of the two
//!   hypotheses), above every stuck column's and every actuator model's (a stuck tendon, a lag
//!   or a rate cap leave innovations an offset fits too) and above every onset at least
//!   [`ONSET_LEAD`] ticks earlier by `bias_limit` (the onset located, the filter watched before
//!   it), its residual within 3 standard deviations of its chi-square mean, no reading
//!   rejected since the onset (outliers the gate let through fit an offset as well), some
//!   tendon commanded since (held still, an offset and a state the readings moved to read the
//!   same) and the sensor's reading not repeated (a frozen sensor is `stuck_sensor`'s); the
//!   estimator then takes back what the bias pulled the estimate off by (its covariance
//!   added), so the excluded sensor's innovations show the whole offset and keep the flag
//!   raised.
//!
//! **Model error before a sensor fault.** A persistent mean with innovations that are small now
//! (the NIS of the accepted readings, exponentially smoothed over about 10 ticks, below
//! `nis_limit`; over the window below 3.5, 3 being consistent), no reading rejected by the gate
//! within the window, and the estimate ready for two windows (its own convergence leaves a mean
//! before that) is what a plant that does not move as `x += dt u` says leaves behind (the
//! estimate lags a rod's real motion), not the jump a sensor's offset makes: then the monitor
//! raises no flag but scales the process noise up ([`HealthMonitor::noise_scale`], doubled per
//! such tick up to `noise_scale_max`; 1: off), so that the filter follows the readings; the
//! scale decays by 1 % per tick back to exactly 1 once the statistic is below the limit. Where
//! the statistic stays below `bias_limit` (as the flag's false-alarm rate requires, the rule on
//! the filter's own model) the scale stays 1 and the filter's numbers are those without.
//! - `actuator` (held): over the last `window` ticks on which the readings were heard (some
//!   accepted, none rejected: on the other ticks the estimate follows the command by
//!   construction, and a rejected outlier is no evidence), some tendon was commanded to move at
//!   least `min_motion` but the estimate (which follows the readings) moved less than
//!   `1 - consistency` of that, and the missing motion exceeds `actuator_sigmas` posterior
//!   standard deviations of that tendon's estimate: the tendon does not do what it is told
//!   (stuck, slipping).
//! - `lockout`: the gate rejected every reading of one sensor for `lockout_ticks` of its readings
//!   in a row; the filter then re-initialises its covariance so that the truth can get back
//!   through the gate.
//!
//! The monitor only judges once the estimate is ready (before that the innovations are large by
//! design), except `stuck_sensor` and `lockout`, which need no converged estimate.
//!
//! A held flag stays raised for `hold_ticks` ticks after the last tick with its evidence, then
//! drops: it clears when the evidence clears (no latch), so a sensor that recovers (a bias that
//! goes away, a frozen reading that lives again) is trusted again without an operator.
//! [`HealthMonitor::reset`] drops them at once.

use std::collections::VecDeque;

use nalgebra::{DMatrix, DVector};

use super::actuator_model::{ActuatorFit, ActuatorModel};
use super::isolation::{BiasSignatures, Innovation, Signatures};
use super::onsets::{BiasFit, BiasOnsets};
use crate::error::Result;

pub use super::health_config::{HealthConfig, ModelErrorFrom, BIAS_EVIDENCE, MAX_HEALTH_WINDOW, MAX_NOISE_SCALE, ONSET_LEAD, ONSET_MIN_AGE};

/// Weight of the previous value in the smoothed NIS of the recent readings (about 10 ticks).
const RECENT_NIS_SMOOTHING: f64 = 0.9;
/// Largest mean NIS over the window (3 dof: 3 when consistent) under which a persistent mean
/// counts as model error: a sensor biased from before the estimate converged leaves the filter
/// fitting it with a mean NIS of 4-5, a one-sigma bias gives 4, the rod's model error 2.9-3.6
/// (measured; the scaled noise brings it down).
const MODEL_ERROR_NIS: f64 = 3.5;
/// Per-tick decay of the process-noise scale once the innovations are consistent again.
const NOISE_SCALE_DECAY: f64 = 0.99;

/// The flags of one tick (see the module documentation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HealthFlags {
    pub rejecting: bool,
    pub inconsistent: bool,
    pub stuck_sensor: bool,
    pub biased_sensor: bool,
    pub actuator: bool,
    pub lockout: bool,
}

impl HealthFlags {
    /// The flag names, in the order of [`HealthFlags::values`].
    pub const NAMES: [&'static str; 6] = ["rejecting", "inconsistent", "stuck_sensor", "biased_sensor", "actuator", "lockout"];

    pub fn values(&self) -> [bool; 6] {
        [self.rejecting, self.inconsistent, self.stuck_sensor, self.biased_sensor, self.actuator, self.lockout]
    }

    /// No flag raised.
    pub fn healthy(&self) -> bool {
        !self.values().iter().any(|v| *v)
    }
}

/// What one tip sensor contributed to one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reading {
    /// No reading (a NaN row) or the tip is not in the estimate yet.
    Missing,
    /// Rejected by the gate.
    Rejected,
    /// Accepted, with its NIS and whitened innovation `L^-1 nu` (`S = L L^T`).
    Accepted { nis: f64, white: [f64; 3] },
    /// Not fused (the sensor is excluded as biased), with the NIS and whitened innovation it
    /// would have had: the evidence that keeps it excluded, or clears.
    Excluded { nis: f64, white: [f64; 3] },
}

/// (rejected, NIS, whitened innovation, fused) of one reading.
type WindowEntry = (bool, f64, [f64; 3], bool);

#[derive(Debug, Clone, Default)]
struct SensorStats {
    /// Per tick of the window: an available reading's entry.
    window: VecDeque<Option<WindowEntry>>,
    /// Ticks since this sensor's bias evidence was last seen (None: none within the hold time).
    bias_quiet: Option<usize>,
    last: Option<[f64; 3]>,
    same: usize,
    /// Rejected readings in a row.
    streak: usize,
}

/// The health monitor of one estimator (N tip sensors, 3N tendons).
#[derive(Debug, Clone)]
pub struct HealthMonitor {
    config: HealthConfig,
    sensors: Vec<SensorStats>,
    /// Per tick: commanded displacement dt*u and estimate displacement (3N each).
    motion: VecDeque<(Vec<f64>, Vec<f64>)>,
    flags: HealthFlags,
    /// Per held flag (stuck_sensor, biased_sensor, actuator): ticks since its evidence was last
    /// seen, None once it has dropped.
    quiet: [Option<usize>; 3],
    counts: [usize; 6],
    reinits: usize,
    mean_nis: f64,
    /// The stuck-column regression and the columns found stuck (latched until [`HealthMonitor::reset`]).
    fit: Signatures,
    /// The same regression with the health window's memory: a stuck tendon the goal needs little
    /// of (a few mm commanded) shows over the window, not within `identify_window`.
    fit_long: Signatures,
    stuck: Vec<bool>,
    /// The column the stuck test names and for how many ticks in a row.
    streak: Option<(usize, usize)>,
    /// Which sensor a bias is on.
    bias: BiasSignatures,
    /// The same per onset tick within `identify_window`: a bias the filter absorbs at once.
    onsets: BiasOnsets,
    /// Without `identify_actuator`: the same actuator models' regressions, observed only (the
    /// prediction keeps the commanded rates), as the alternative a bias must beat.
    lag_alt: ActuatorFit,
    /// A bias the onset banks named this tick (raises `biased_sensor`).
    onset_named: bool,
    /// Ticks since the gate last rejected a reading.
    since_rejected: usize,
    /// Per recent tick (the onset banks' span): the largest commanded tendon displacement \[m\]
    /// (an onset bank names a bias only where some tendon was commanded since its onset).
    recent_motion: VecDeque<f64>,
    /// The state offset (3N) the named bias left in the estimate and its covariance, for the
    /// estimator to take back ([`HealthMonitor::take_correction`]).
    correction: Option<(DVector<f64>, DMatrix<f64>)>,
    /// Per sensor: excluded from the update as biased.
    excluded: Vec<bool>,
    /// NIS of the accepted readings, exponentially smoothed over the ticks that had any.
    recent_nis: f64,
    /// Factor on the process noise (1 unless the innovations show model error).
    noise_scale: f64,
    /// Ticks on which the scale was above 1.
    adapted_ticks: usize,
    /// Ticks the estimate has been ready in a row.
    ready_ticks: usize,
    /// The actuator model's regression and the model identified.
    actuator: ActuatorFit,
    /// Control period of the last command \[s\].
    dt: f64,
}

impl HealthMonitor {
    pub fn new(config: HealthConfig, n_segments: usize) -> Result<Self> {
        config.validate()?;
        let window = config.window;
        let span = config.identify_window;
        Ok(HealthMonitor {
            config,
            sensors: vec![SensorStats::default(); n_segments],
            motion: VecDeque::new(),
            flags: HealthFlags::default(),
            quiet: [None; 3],
            counts: [0; 6],
            reinits: 0,
            mean_nis: f64::NAN,
            fit: Signatures::new(3 * n_segments),
            fit_long: Signatures::new(3 * n_segments),
            bias: BiasSignatures::new(n_segments, 3 * n_segments, window),
            onsets: BiasOnsets::new(n_segments, 3 * n_segments, span),
            lag_alt: ActuatorFit::new(3 * n_segments),
            onset_named: false,
            since_rejected: 0,
            recent_motion: VecDeque::new(),
            correction: None,
            stuck: vec![false; 3 * n_segments],
            streak: None,
            excluded: vec![false; n_segments],
            recent_nis: f64::NAN,
            noise_scale: 1.0,
            adapted_ticks: 0,
            ready_ticks: 0,
            actuator: ActuatorFit::new(3 * n_segments),
            dt: 0.0,
        })
    }

    /// Per tendon: found stuck (the estimator predicts it still, the navigator holds it fixed).
    pub fn stuck_tendons(&self) -> &[bool] {
        &self.stuck
    }

    /// The actuator model the prediction uses (None: the commanded rates).
    pub fn actuator_model(&self) -> Option<&ActuatorModel> {
        self.actuator.model()
    }

    /// The rates the prediction is to use for the commanded `u` (3N) over a tick of `dt` \[s\]:
    /// the identified actuator model's (stuck columns 0), None without one (then `u`). Changes
    /// nothing ([`HealthMonitor::actuate`] steps the model).
    pub fn predicted_rates(&self, u: &[f64], dt: f64) -> Option<Vec<f64>> {
        if self.config.isolate && self.config.identify_actuator {
            self.actuator.peek(u, &self.stuck, dt)
        } else {
            None
        }
    }

    /// Steps the actuator model's candidates with the commanded `u` (3N) of this tick; call once
    /// per tick before [`HealthMonitor::update`].
    pub fn actuate(&mut self, u: &[f64], dt: f64) {
        self.dt = dt;
        if !self.config.enabled {
            return;
        }
        if self.config.isolate && self.config.identify_actuator {
            self.actuator.command(u, &self.stuck, dt);
        } else if self.config.isolate {
            self.lag_alt.command(u, &self.stuck, dt);
        }
    }

    /// The state offset (3N) a bias named by the onset banks left in the estimate and its
    /// covariance (3N x 3N), once: the estimator subtracts the offset and adds the covariance.
    pub fn take_correction(&mut self) -> Option<(DVector<f64>, DMatrix<f64>)> {
        self.correction.take()
    }

    /// Per tip sensor: excluded from the update as biased.
    pub fn excluded_sensors(&self) -> &[bool] {
        &self.excluded
    }

    /// Some flag is raised that isolation has not dealt with: the estimate is not to be navigated
    /// on. With `isolate`, `actuator` is dealt with while its evidence is a stuck column
    /// identified, and `biased_sensor` while each biased sensor is excluded (one sensor at least
    /// still fused).
    pub fn unhandled(&self) -> bool {
        let f = self.flags;
        if !self.config.isolate {
            return !f.healthy();
        }
        let stuck = self.stuck.iter().any(|s| *s);
        let excluded = self.excluded.iter().any(|s| *s);
        f.rejecting || f.inconsistent || f.stuck_sensor || f.lockout || (f.actuator && !stuck) || (f.biased_sensor && !excluded)
    }

    pub fn config(&self) -> &HealthConfig {
        &self.config
    }

    /// The flags of the last tick.
    pub fn flags(&self) -> HealthFlags {
        self.flags
    }

    /// Ticks on which each flag was raised, in the order of [`HealthFlags::NAMES`].
    pub fn counts(&self) -> [usize; 6] {
        self.counts
    }

    /// Covariance re-initialisations after lockouts.
    pub fn reinits(&self) -> usize {
        self.reinits
    }

    /// Mean NIS of the accepted readings over the window (NaN without any).
    pub fn mean_nis(&self) -> f64 {
        self.mean_nis
    }

    /// Factor on the process noise for the next prediction (1 unless the innovations show model
    /// error; see the module documentation).
    pub fn noise_scale(&self) -> f64 {
        self.noise_scale
    }

    /// Ticks on which the process noise was scaled up.
    pub fn adapted_ticks(&self) -> usize {
        self.adapted_ticks
    }

    /// Drops the held flags at once and forgets the evidence (after the fault was dealt with).
    pub fn reset(&mut self) {
        self.quiet = [None; 3];
        self.flags.stuck_sensor = false;
        self.flags.biased_sensor = false;
        self.flags.actuator = false;
        for s in &mut self.sensors {
            s.window.clear();
            s.same = 0;
        }
        self.motion.clear();
        for s in &mut self.sensors {
            s.streak = 0;
            s.bias_quiet = None;
        }
        self.clear_banks();
        self.actuator.clear();
        self.stuck.iter_mut().for_each(|s| *s = false);
        self.excluded.iter_mut().for_each(|s| *s = false);
        self.onset_named = false;
        self.correction = None;
    }

    /// One tick: the raw readings `y` (3N, NaN rows missing), what became of each sensor's
    /// reading, the commanded displacement `dt u` and the estimate's displacement (3N each), and
    /// whether the estimate is ready. Returns whether the filter should re-initialise (lockout).
    /// `spread`: the posterior standard deviation of each state (3N; empty: none). `innovation`:
    /// the update of this tick (None: nothing fused or the estimate not ready), for the stuck
    /// columns' signatures ([`super::isolation`]).
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        y: &[f64],
        readings: &[Reading],
        commanded: &[f64],
        moved: &[f64],
        spread: &[f64],
        innovation: Option<&Innovation>,
        ready: bool,
    ) -> bool {
        if !self.config.enabled {
            // Nothing watched: every flag, bank and adaptation stays as constructed.
            return false;
        }
        let w = self.config.window;
        let mut flags = HealthFlags::default();
        let mut locked = false;
        // A still robot's noise-free (or quantised) sensor repeats its reading: only a reading
        // frozen while the tendons are commanded to move counts.
        let moving = commanded.iter().any(|v| *v != 0.0);
        let mut nis_sum = 0.0;
        let mut nis_n = 0usize;
        let (mut tick_nis, mut tick_n) = (0.0, 0usize);
        let mut bias_over = false;
        let mut any_rejected = false;
        self.ready_ticks = if ready { self.ready_ticks + 1 } else { 0 };
        for (i, s) in self.sensors.iter_mut().enumerate() {
            let yi = &y[3 * i..3 * i + 3];
            if yi.iter().all(|v| !v.is_nan()) {
                let r = [yi[0], yi[1], yi[2]];
                s.same = if s.last != Some(r) {
                    0
                } else if moving {
                    s.same + 1
                } else {
                    s.same
                };
                s.last = Some(r);
                if s.same + 1 >= self.config.stuck_ticks {
                    flags.stuck_sensor = true;
                }
            }
            let entry = match readings.get(i).copied().unwrap_or(Reading::Missing) {
                Reading::Missing => None,
                Reading::Rejected => Some((true, 0.0, [0.0; 3], true)),
                Reading::Accepted { nis, white } => {
                    tick_nis += nis;
                    tick_n += 1;
                    Some((false, nis, white, true))
                }
                Reading::Excluded { nis, white } => Some((false, nis, white, false)),
            };
            match entry {
                Some((true, ..)) => s.streak += 1,
                Some((false, _, _, true)) => s.streak = 0,
                _ => {}
            }
            locked |= s.streak >= self.config.lockout_ticks;
            s.window.push_back(if ready { entry } else { None });
            if s.window.len() > w {
                s.window.pop_front();
            }
            let (mut avail, mut rej, mut k) = (0usize, 0usize, 0usize);
            let mut sum = [0.0; 3];
            for (rejected, nis, white, fused) in s.window.iter().flatten() {
                avail += 1;
                if *rejected {
                    rej += 1;
                } else {
                    k += 1;
                    if *fused {
                        nis_sum += nis;
                        nis_n += 1;
                    }
                    (0..3).for_each(|j| sum[j] += white[j]);
                }
            }
            any_rejected |= rej > 0;
            // Judge a sensor only on a well-filled window.
            if avail >= w / 2 && rej as f64 > self.config.rejected_rate * avail as f64 {
                flags.rejecting = true;
            }
            let biased = k >= w / 2 && sum.iter().map(|v| v * v).sum::<f64>() / k as f64 > self.config.bias_limit;
            if biased {
                bias_over = true;
            }
            s.bias_quiet = if biased { Some(0) } else { s.bias_quiet.map(|t| t + 1).filter(|t| *t < self.config.hold_ticks) };
        }
        self.mean_nis = if nis_n > 0 { nis_sum / nis_n as f64 } else { f64::NAN };
        if nis_n >= w / 2 && self.mean_nis > self.config.nis_limit {
            flags.inconsistent = true;
        }
        if tick_n > 0 {
            let v = tick_nis / tick_n as f64;
            self.recent_nis = if self.recent_nis.is_nan() { v } else { RECENT_NIS_SMOOTHING * self.recent_nis + (1.0 - RECENT_NIS_SMOOTHING) * v };
        }
        // A persistent mean under small innovations now: model error, answered by the process
        // noise; otherwise a sensor's bias (module documentation).
        // Not within two windows of readiness: the filter's own convergence leaves a mean there.
        let settled = match self.config.model_error_from {
            ModelErrorFrom::Ready => true,
            ModelErrorFrom::Auto | ModelErrorFrom::Settled => self.ready_ticks >= 2 * w,
        };
        let model_error = settled
            && bias_over
            && !any_rejected
            && self.config.noise_scale_max > 1.0
            && self.recent_nis < self.config.nis_limit
            && self.mean_nis < MODEL_ERROR_NIS;
        if model_error {
            self.noise_scale = (2.0 * self.noise_scale).min(self.config.noise_scale_max);
        } else {
            flags.biased_sensor = bias_over;
            if self.noise_scale > 1.0 && !bias_over {
                self.noise_scale = (NOISE_SCALE_DECAY * self.noise_scale).max(1.0);
            }
        }
        if self.noise_scale > 1.0 {
            self.adapted_ticks += 1;
        }

        // Only ticks on which the readings were heard (some accepted, none rejected) say how
        // the tendons moved: on the others the estimate follows the command by construction.
        let heard = readings.iter().any(|r| matches!(r, Reading::Accepted { .. })) && !readings.iter().any(|r| matches!(r, Reading::Rejected));
        self.recent_motion.push_back(commanded.iter().fold(0.0, |m: f64, c| m.max(c.abs())));
        if self.recent_motion.len() > self.config.identify_window {
            self.recent_motion.pop_front();
        }
        self.since_rejected = if readings.iter().any(|r| matches!(r, Reading::Rejected)) { 0 } else { self.since_rejected + 1 };
        if heard {
            self.motion.push_back((commanded.to_vec(), moved.to_vec()));
            if self.motion.len() > w {
                self.motion.pop_front();
            }
        }
        // A frozen or rejected reading explains innovations that do not follow the command.
        let explained = flags.stuck_sensor || self.quiet[0].is_some() || flags.rejecting;
        // A bias flag about to be raised (not held yet): a stuck column may explain it better.
        let bias_onset = flags.biased_sensor && self.quiet[1].is_none();
        if self.config.isolate && self.isolate(commanded, innovation, ready && !explained, bias_onset) {
            // Explained by the stuck column.
            flags.biased_sensor = false;
            flags.inconsistent = false;
        }
        if std::mem::take(&mut self.onset_named) {
            flags.biased_sensor = true;
        }
        if self.stuck.iter().any(|s| *s) {
            flags.actuator = true;
        }
        if ready && self.motion.len() == w {
            for j in 0..commanded.len() {
                let (c, e) = self.motion.iter().fold((0.0, 0.0), |(c, e), (cm, mv)| (c + cm[j], e + mv[j]));
                let missing = (c - e) * c.signum();
                let sd = spread.get(j).copied().unwrap_or(0.0);
                if c.abs() >= self.config.min_motion && missing > self.config.consistency * c.abs() && missing > self.config.actuator_sigmas * sd {
                    flags.actuator = true;
                }
            }
        }

        let reinit = locked;
        flags.lockout = reinit;
        if reinit {
            self.reinits += 1;
            // The re-initialised estimate jumps: that is no evidence about the actuators.
            self.motion.clear();
            self.clear_banks();
            for s in &mut self.sensors {
                s.window.clear();
                s.streak = 0;
            }
        }

        // Held flags: raised while the evidence is seen and `hold_ticks` ticks after.
        let hold = self.config.hold_ticks;
        let evidence = [flags.stuck_sensor, flags.biased_sensor, flags.actuator];
        for (q, e) in self.quiet.iter_mut().zip(evidence) {
            *q = if e { Some(0) } else { q.map(|t| t + 1).filter(|t| *t < hold) };
        }
        flags.stuck_sensor = self.quiet[0].is_some();
        flags.biased_sensor = self.quiet[1].is_some();
        flags.actuator = self.quiet[2].is_some();
        for (c, v) in self.counts.iter_mut().zip(flags.values()) {
            *c += usize::from(v);
        }
        self.flags = flags;
        reinit
    }

    /// Drops the statistics gathered under the prediction before (the innovations' fits, the
    /// bias and motion statistics, every sensor's window and quiet time): they were those of a
    /// prediction that has just changed (a stuck column held, an actuator model identified).
    /// Drops the fault banks' evidence (the stuck-column fits, the bias banks, the onset banks,
    /// the actuator grid): what they held was about a prediction or a state that no longer holds.
    fn clear_banks(&mut self) {
        self.fit.clear();
        self.fit_long.clear();
        self.bias.clear();
        self.onsets.clear();
        self.lag_alt.forget();
    }

    fn forget_prediction_statistics(&mut self) {
        self.clear_banks();
        self.motion.clear();
        for s in &mut self.sensors {
            s.window.clear();
            s.bias_quiet = None;
        }
        self.quiet[1] = None;
    }

    /// The sensor whose onset banks name a bias (module documentation), and its fit: a bank at
    /// least [`ONSET_MIN_AGE`] ticks old whose statistic exceeds [`BIAS_EVIDENCE`] `bias_limit`,
    /// every other sensor's best by `bias_limit` (the likelihood ratio between the two
    /// hypotheses), every stuck column's and actuator model's statistic and every onset
    /// [`ONSET_LEAD`] ticks or more earlier by `bias_limit`.
    fn onset_bias(&self) -> Option<(usize, BiasFit)> {
        let limit = self.config.bias_limit;
        let fits: Vec<Option<BiasFit>> = (0..self.excluded.len()).map(|i| self.onsets.best(i, ONSET_MIN_AGE, ONSET_LEAD)).collect();
        let stat = |f: &Option<BiasFit>| f.as_ref().map_or(0.0, |f| f.statistic);
        let i = (0..fits.len()).max_by(|a, b| stat(&fits[*a]).total_cmp(&stat(&fits[*b])))?;
        let best = stat(&fits[i]);
        let others = (0..fits.len()).filter(|k| *k != i).map(|k| stat(&fits[k])).fold(0.0, f64::max);
        let frac = self.config.stuck_fraction;
        let stuck = [&self.fit, &self.fit_long].iter().filter_map(|f| f.strongest(frac)).map(|(_, e)| e.statistic).fold(0.0, f64::max);
        // An actuator that lags or saturates also leaves innovations a sensor's offset fits.
        let lag = if self.config.identify_actuator { &self.actuator } else { &self.lag_alt }.best_statistic(frac);
        // The bias must leave nothing but noise: its residual within 3 standard deviations of
        // its chi-square mean (outliers or a plant that does not follow the command leave more).
        // No reading rejected since the onset: outliers the gate let through fit an offset too.
        // Some tendon commanded since the onset: held still, an offset on a sensor and a state the
        // readings moved the estimate to read the same (a filter still converging on a still
        // robot looks like an absorbed bias); only motion tells them apart.
        let explains = fits[i].as_ref().is_some_and(|f| {
            f.residual <= 1.0 + 3.0 * (2.0 / f.dof as f64).sqrt()
                && self.since_rejected >= f.age
                && self.recent_motion.iter().rev().take(f.age).any(|m| *m > 0.0)
        });
        // The onset located: the filter trusted for a while before it, and the bias fitting
        // from there on better than from any earlier tick (ONSET_LEAD).
        let located = fits[i].as_ref().is_some_and(|f| f.earlier.is_some_and(|e| f.statistic - e > limit));
        // A reading repeated while the tendons move is a frozen sensor's (stuck_sensor follows
        // within stuck_ticks), whose innovations grow as the robot moves away: no offset.
        let live = self.sensors[i].same == 0;
        if best > BIAS_EVIDENCE * limit && best - others > limit && best > stuck.max(lag) && explains && located && live {
            fits[i].clone().map(|f| (i, f))
        } else {
            None
        }
    }

    /// The isolation part of a tick: the stuck-column regression (a column found stuck is
    /// latched; the statistics it spoiled are forgotten) and the biased sensors to exclude.
    /// `ready`: the estimate ready and no other flag explaining the innovations. Returns whether
    /// a column was found stuck this tick.
    fn isolate(&mut self, commanded: &[f64], innovation: Option<&Innovation>, ready: bool, bias_onset: bool) -> bool {
        let cfg = self.config.clone();
        // A column held fixed is commanded nothing: its motion says nothing more.
        let held: Vec<f64> = commanded.iter().zip(&self.stuck).map(|(c, s)| if *s { 0.0 } else { *c }).collect();
        if ready {
            self.fit.step(&held, innovation, cfg.identify_window);
            self.fit_long.step(&held, innovation, cfg.window);
            self.bias.step(innovation);
            self.onsets.step(innovation);
            if !cfg.identify_actuator {
                self.lag_alt.observe_all(innovation, self.dt, cfg.window);
            }
        } else {
            self.clear_banks();
            self.actuator.forget();
        }
        // The short memory first (a stuck tendon the goal needs shows within it), else the window's.
        let candidate = if ready {
            self.fit.stuck(cfg.identify_sigmas, cfg.stuck_fraction).or_else(|| self.fit_long.stuck(cfg.identify_sigmas, cfg.stuck_fraction))
        } else {
            None
        };
        // The same column named `identify_ticks` ticks in a row.
        self.streak = match (candidate, self.streak) {
            (Some(j), Some((k, n))) if j == k => Some((j, n + 1)),
            (Some(j), _) => Some((j, 1)),
            (None, _) => None,
        };
        let mut found = self.streak.filter(|(_, n)| *n >= cfg.identify_ticks).map(|(j, _)| j);
        if found.is_none() && ready && bias_onset {
            // The bias statistic is about to flag: a stuck column whose signature explains the
            // window's innovations better than any sensor's offset does (its statistic above
            // `bias_limit` and above every bias bank's) is the fault, named now.
            let floor = cfg.bias_limit.max(self.bias.best());
            found = self.fit_long.strongest(cfg.stuck_fraction).filter(|(_, e)| e.statistic > floor).map(|(j, _)| j);
        }
        // The actuator model: identified (or replaced) from the same innovations.
        let modelled = ready && cfg.identify_actuator && {
            let (dt, w, sig, frac, ticks) = (self.dt, cfg.window, cfg.identify_sigmas, cfg.stuck_fraction, cfg.identify_ticks);
            self.actuator.step(innovation, dt, w, sig, frac, ticks)
        };
        if modelled && found.is_none() {
            // The statistics of the time before were those of the old prediction.
            self.forget_prediction_statistics();
        }
        if let Some(j) = found {
            self.streak = None;
            self.stuck[j] = true;
            // The innovations, the estimate's motion and the bias statistics of the time before
            // were those of a wrong prediction; a sensor excluded on them is trusted again.
            self.forget_prediction_statistics();
        }
        if found.is_none() && ready && self.excluded.len() >= 2 && !self.excluded.iter().any(|e| *e) {
            if let Some((i, fit)) = self.onset_bias() {
                self.excluded[i] = true;
                self.sensors[i].bias_quiet = Some(0);
                self.onset_named = true;
                self.correction = self.onsets.correction(&fit);
                // The innovations and the motion of the time before were the bias's.
                self.clear_banks();
                self.motion.clear();
                self.streak = None;
            }
        }
        // While some sensor's bias evidence lasts, exclude one sensor: the one the bias banks name
        // (the filter spreads a bias over the segments: the flagged sensor may be a neighbour).
        let flagged = self.sensors.iter().position(|s| s.bias_quiet.is_some());
        match flagged {
            None => self.excluded.iter_mut().for_each(|e| *e = false),
            Some(_) if self.excluded.iter().any(|e| *e) || self.excluded.len() < 2 => {}
            Some(_) if !ready => {}
            Some(_) => {
                // Only a sensor the banks name with evidence of their own (else: safe mode).
                if let Some(j) = self.bias.biased(BIAS_EVIDENCE * cfg.bias_limit) {
                    self.excluded[j] = true;
                }
            }
        }
        found.is_some() || modelled
    }
}

#[cfg(test)]
#[path = "health_tests.rs"]
mod tests;
