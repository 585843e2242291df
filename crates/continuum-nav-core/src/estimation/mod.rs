//! The state-space model (eqs. 11.4-11.9) and the multistage extended Kalman filter of
//! Algorithm 1: x = q, x_{k+1} = x_k + dt u_k (A = I), y = tip positions of the active segments
//! (C = their stacked analytic Jacobians). Segment n+1 joins once the tip error of the first n is
//! below the threshold delta; a joining segment starts on the single arc through its measured tip.
//!
//! Acquisition ([`Acquisition::Reacquire`], the default): the chi-square gate compares a reading
//! with `S = C P C^T + R`, which is honest only near the linearisation point. From a straight
//! estimate of a strongly bent robot the true tip lies far outside that linear spread (the tip's
//! axial shortening is second order in the bend, so `S` has almost no spread along the axis), and
//! a gate applied there rejects the truth; re-initialising only `P` around the same estimate
//! rebuilds the same `S`. So a tip is gated only once the estimate of its segments has met the
//! threshold, a lockout (which then means the robot no longer fits a converged estimate) starts a
//! fresh multistage pass from the current readings, and a clamp to the tendon limits that moves the
//! estimate by d widens `P` by d d^T (the estimate did not take the correction `P` shrank for).

use nalgebra::{DMatrix, DVector, Vector3};

pub mod actuator_model;
mod config;
pub mod health;
mod health_config;
pub mod isolation;
pub mod onsets;

pub use config::{Acquisition, EkfSettings, EstimatorConfig, InitState, DEFAULT_MEASUREMENT_NOISE};
pub use health::{HealthConfig, HealthFlags, HealthMonitor, ModelErrorFrom, Reading};
use isolation::Innovation;

use crate::error::{check_finite, check_len, invalid, Error, Result};
use crate::kinematics::Robot;

/// The multistage EKF.
#[derive(Debug, Clone)]
pub struct MultistageEkf {
    robot: Robot,
    settings: EkfSettings,
    x: Vec<f64>,
    p: DMatrix<f64>,
    n_active: usize,
    smoothed: Vec<Option<Vector3<f64>>>,
    error: f64,
    ready: bool,
    steps: usize,
    stage_start: usize,
    join_steps: Vec<usize>,
    ready_step: Option<usize>,
    rejected: usize,
    /// Per segment: its tip's readings are gated (the estimate met the threshold with it active
    /// since the last (re)initialisation). Unused with [`Acquisition::Gated`].
    acquired: Vec<bool>,
    min_dwell: usize,
    health: HealthMonitor,
}

impl MultistageEkf {
    /// A filter starting from the estimate `x0` (3N; zeros = straight).
    pub fn new(robot: Robot, settings: EkfSettings, x0: &[f64]) -> Result<Self> {
        let n3 = robot.n_tendons();
        settings.validate(n3)?;
        robot.check_q("x0", x0)?;
        let n = robot.n_segments();
        let n_active = if settings.all_segments { n } else { 1 };
        let mut p = DMatrix::zeros(n3, n3);
        for k in 0..3 * n_active {
            p[(k, k)] = settings.initial_covariance;
        }
        let min_dwell = (1.0 / (1.0 - settings.error_smoothing)).ceil() as usize;
        let health = HealthMonitor::new(settings.health.clone(), n)?;
        let mut x = x0.to_vec();
        if settings.clamp {
            robot.clamp_to_limits(&mut x);
        }
        Ok(MultistageEkf {
            robot,
            settings,
            x,
            p,
            n_active,
            smoothed: vec![None; n],
            error: f64::INFINITY,
            ready: false,
            steps: 0,
            stage_start: 0,
            join_steps: vec![0; n_active],
            ready_step: None,
            rejected: 0,
            acquired: vec![false; n],
            min_dwell,
            health,
        })
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    pub fn settings(&self) -> &EkfSettings {
        &self.settings
    }
    /// The estimate of all 3N tendon deviations (inactive segments: their initial value
    /// integrated open loop).
    pub fn state(&self) -> &[f64] {
        &self.x
    }
    /// The full 3N x 3N covariance (zero outside the active block).
    pub fn covariance(&self) -> &DMatrix<f64> {
        &self.p
    }
    pub fn active_segments(&self) -> usize {
        self.n_active
    }
    /// All segments in and the smoothed tip error below the threshold (latched until a lockout
    /// re-initialises the filter).
    pub fn ready(&self) -> bool {
        self.ready
    }
    /// Max over active tips of the smoothed residual norm \[m\].
    pub fn error(&self) -> f64 {
        self.error
    }
    pub fn steps(&self) -> usize {
        self.steps
    }
    /// Step counts at which each segment joined (index i: segment i).
    pub fn join_steps(&self) -> &[usize] {
        &self.join_steps
    }
    pub fn ready_step(&self) -> Option<usize> {
        self.ready_step
    }
    /// Per segment: whether its tip's readings are gated (see [`Acquisition`]).
    pub fn acquired(&self) -> &[bool] {
        &self.acquired
    }
    /// Readings rejected by the outlier gate so far.
    pub fn rejected(&self) -> usize {
        self.rejected
    }
    /// The health monitor (flags, counts, statistics of the accepted readings).
    pub fn health(&self) -> &HealthMonitor {
        &self.health
    }
    /// No health flag raised on the last tick.
    pub fn healthy(&self) -> bool {
        self.health.flags().healthy()
    }
    /// Ready and no flag raised that the monitor has not isolated (a stuck tendon held fixed, a
    /// biased sensor excluded: [`HealthMonitor::unhandled`]): the estimate may be navigated on.
    pub fn trusted(&self) -> bool {
        self.ready && !self.health.unhandled()
    }
    /// Per tendon: found stuck, predicted still (the navigator is to hold it fixed).
    pub fn stuck_tendons(&self) -> &[bool] {
        self.health.stuck_tendons()
    }
    /// Drops the health monitor's held flags at once (after a fault was dealt with).
    pub fn reset_health(&mut self) {
        self.health.reset();
    }

    /// Replaces the estimate (e.g. from an external initialisation); clamped to the limits.
    pub fn set_state(&mut self, x: &[f64]) -> Result<()> {
        self.robot.check_q("state", x)?;
        self.x.copy_from_slice(x);
        if self.settings.clamp {
            self.robot.clamp_to_limits(&mut self.x);
        }
        Ok(())
    }

    /// One tick of Algorithm 1: predict with the rate `u` (3N) applied over the last tick, update
    /// with the tip readings `y` (3N, tip i at 3i..3i+3; a row with any NaN is a missing reading),
    /// then maybe let the next segment join. On error the filter is unchanged.
    pub fn step(&mut self, u: &[f64], y: &[f64]) -> Result<&[f64]> {
        let n3 = self.robot.n_tendons();
        check_len("u", u, n3)?;
        check_finite("u", u)?;
        check_len("y", y, n3)?;
        if let Some(i) = y.iter().position(|v| v.is_infinite()) {
            return Err(invalid("y", "finite readings or NaN rows for missing ones", format!("{} at index {i}", y[i])));
        }
        let dt = self.settings.dt;
        let na = 3 * self.n_active;
        let mut readings = vec![Reading::Missing; self.robot.n_segments()];

        // Predict: A = I, B = dt I; a tendon found stuck does not move, whatever it is told. With
        // an actuator model identified (health.identify_actuator) the rates are the model's.
        let modelled = self.health.predicted_rates(u, dt);
        let rates: &[f64] = modelled.as_deref().unwrap_or(u);
        let stuck = self.health.stuck_tendons();
        let mut x: Vec<f64> = self.x.iter().zip(rates).zip(stuck).map(|((x, u), s)| if *s { *x } else { x + dt * u }).collect();
        if self.robot.check_q("state", &x).is_err() {
            return Err(invalid("u", "rates that keep every arc length positive", "rates that do not"));
        }
        let mut p = self.p.clone();
        // 1 unless the health monitor saw model error (health.rs): then the filter follows.
        let scale = self.health.noise_scale();
        for r in 0..na {
            for c in 0..na {
                p[(r, c)] += scale * self.settings.process_noise[(r, c)];
            }
        }

        // Update with the available, plausible readings of the active tips.
        let frames = self.robot.frames(&x, true);
        let mut jac = vec![0.0; 3 * n3];
        let avail: Vec<usize> = (0..self.n_active).filter(|&i| y[3 * i..3 * i + 3].iter().all(|v| !v.is_nan())).collect();
        let excluded = self.health.excluded_sensors();
        let measured: Vec<usize> = avail.iter().copied().filter(|&i| !excluded[i]).collect();
        let mut c_all = DMatrix::zeros(3 * avail.len(), na);
        let mut nu_all = DVector::zeros(3 * avail.len());
        for (k, &i) in avail.iter().enumerate() {
            let pose = self.robot.pose_jacobian_at(&frames, (i + 1) as f64, &mut jac);
            for r in 0..3 {
                nu_all[3 * k + r] = y[3 * i + r] - pose.p[r];
                for col in 0..na {
                    c_all[(3 * k + r, col)] = jac[r * n3 + col];
                }
            }
        }
        // The update's terms for the stuck columns' signatures (the estimate ready, every segment in).
        let signatures = self.settings.health.isolate && self.ready && self.n_active == self.robot.n_segments();
        let mut innovation: Option<Innovation> = None;
        if avail.len() > measured.len() {
            // The excluded sensors: what their innovation would be, for the monitor only.
            let rows: Vec<usize> = avail.iter().enumerate().filter(|(_, i)| excluded[**i]).flat_map(|(k, _)| 3 * k..3 * k + 3).collect();
            let ex: Vec<usize> = avail.iter().copied().filter(|&i| excluded[i]).collect();
            let mut r_ex = DMatrix::zeros(rows.len(), rows.len());
            for (a, &ia) in ex.iter().enumerate() {
                r_ex.view_mut((3 * a, 3 * a), (3, 3)).copy_from(&self.settings.measurement_noise.view((3 * ia, 3 * ia), (3, 3)));
            }
            for (k, st) in innovation_stats(&p, &c_all.select_rows(&rows), &r_ex, &nu_all.select_rows(&rows), na).into_iter().enumerate() {
                if let Reading::Accepted { nis, white } = st {
                    readings[ex[k]] = Reading::Excluded { nis, white };
                }
            }
        }
        if !measured.is_empty() {
            let m = 3 * measured.len();
            let (mut c, mut nu) = if measured.len() == avail.len() {
                (c_all, nu_all)
            } else {
                let rows: Vec<usize> = avail.iter().enumerate().filter(|(_, i)| !excluded[**i]).flat_map(|(k, _)| 3 * k..3 * k + 3).collect();
                (c_all.select_rows(&rows), nu_all.select_rows(&rows))
            };
            let mut r = DMatrix::zeros(m, m);
            for (a, &ia) in measured.iter().enumerate() {
                for (b, &ib) in measured.iter().enumerate() {
                    r.view_mut((3 * a, 3 * b), (3, 3)).copy_from(&self.settings.measurement_noise.view((3 * ia, 3 * ib), (3, 3)));
                }
            }
            let stats = innovation_stats(&p, &c, &r, &nu, na);
            // The gate of each measured reading (0: not gated, its segments not acquired yet).
            let gates: Vec<f64> = measured.iter().map(|&i| self.gate_of(i)).collect();
            // Fast path: every active tip measured and plausible, a fixed-size problem for the
            // usual robot sizes (same algebra, stack-allocated and unrolled by nalgebra).
            if m == na {
                let fast = match na {
                    3 => fixed_update::<3>(&p, &c, &r, &nu, &gates),
                    6 => fixed_update::<6>(&p, &c, &r, &nu, &gates),
                    9 => fixed_update::<9>(&p, &c, &r, &nu, &gates),
                    12 => fixed_update::<12>(&p, &c, &r, &nu, &gates),
                    _ => None,
                };
                if let Some((dx, pn)) = fast {
                    if dx.iter().any(|v| !v.is_finite()) || pn.iter().any(|v| !v.is_finite()) {
                        return Err(Error::Numerical("EKF update".into()));
                    }
                    if signatures {
                        innovation = innovation_terms(&p, &c, &r, &nu, na, measured.clone());
                    }
                    for j in 0..na {
                        x[j] += dx[j];
                    }
                    p.view_mut((0, 0), (na, na)).copy_from(&pn);
                    for (k, &i) in measured.iter().enumerate() {
                        readings[i] = stats[k];
                    }
                    return self.finish(x, p, y, (u, modelled.as_deref()), &readings, innovation);
                }
            }
            let pa = p.view((0, 0), (na, na)).into_owned();
            let mut pct = &pa * c.transpose();
            let mut s = &c * &pct + &r;
            // Chi-square gate on each reading with its own 3 x 3 block of S (computed once).
            let mut keep: Vec<usize> = Vec::with_capacity(measured.len());
            for k in 0..measured.len() {
                let ok = gates[k] <= 0.0 || {
                    let sk = s.fixed_view::<3, 3>(3 * k, 3 * k).into_owned();
                    let nk = nu.fixed_rows::<3>(3 * k).into_owned();
                    sk.cholesky().is_some_and(|ch| nk.dot(&ch.solve(&nk)) <= gates[k])
                };
                if ok {
                    keep.push(k);
                    readings[measured[k]] = stats[k];
                } else {
                    self.rejected += 1;
                    readings[measured[k]] = Reading::Rejected;
                }
            }
            if keep.len() < measured.len() {
                let rows: Vec<usize> = keep.iter().flat_map(|&k| 3 * k..3 * k + 3).collect();
                c = c.select_rows(&rows);
                nu = nu.select_rows(&rows);
                pct = pct.select_columns(&rows);
                s = s.select_rows(&rows).select_columns(&rows);
                r = r.select_rows(&rows).select_columns(&rows);
            }
            if !keep.is_empty() {
                if signatures {
                    innovation = innovation_terms(&p, &c, &r, &nu, na, keep.iter().map(|&k| measured[k]).collect());
                }
                let ch = s.cholesky().ok_or_else(|| Error::Numerical("innovation covariance".into()))?;
                // K = P C^T S^-1  <=>  S K^T = C P.
                let k = ch.solve(&pct.transpose()).transpose();
                let dx = &k * nu;
                // Joseph form: (I - KC) P (I - KC)^T + K R K^T, symmetrised.
                let ikc = DMatrix::identity(na, na) - &k * &c;
                let mut pn = &ikc * pa * ikc.transpose() + &k * r * k.transpose();
                for i in 0..na {
                    for j in 0..i {
                        let v = 0.5 * (pn[(i, j)] + pn[(j, i)]);
                        pn[(i, j)] = v;
                        pn[(j, i)] = v;
                    }
                }
                if dx.iter().any(|v| !v.is_finite()) || pn.iter().any(|v| !v.is_finite()) {
                    return Err(Error::Numerical("EKF update".into()));
                }
                for j in 0..na {
                    x[j] += dx[j];
                }
                p.view_mut((0, 0), (na, na)).copy_from(&pn);
            }
        }
        self.finish(x, p, y, (u, modelled.as_deref()), &readings, innovation)
    }

    /// Clamps, checks and stores the posterior, then DetermineError (on the accepted readings
    /// only: a rejected outlier says nothing about the estimate), the health monitor (a lockout
    /// re-initialises the covariance) and the stage switch.
    /// `u`: the commanded rates and the actuator model's rates the prediction used (None: `u`).
    fn finish(
        &mut self,
        mut x: Vec<f64>,
        mut p: DMatrix<f64>,
        y: &[f64],
        u: (&[f64], Option<&[f64]>),
        readings: &[Reading],
        innovation: Option<Innovation>,
    ) -> Result<&[f64]> {
        let (u, modelled) = u;
        if self.settings.clamp {
            let free = x.clone();
            self.robot.clamp_to_limits(&mut x);
            if self.settings.acquisition == Acquisition::Reacquire {
                // The clamp moved the estimate by d without any reading saying so: P shrank for
                // a correction the estimate did not take; P + d d^T covers it, so that the gate
                // stays open to the readings that disagree. Only on acquired segments: while
                // acquiring, nothing is gated, and the widened P makes the next linearised
                // update overshoot into the limits again (measured: 10 of 60 bent poses then
                // ended > 5 mm off, 0 of 60 without).
                let na = 3 * self.n_active;
                let d: Vec<f64> = (0..na).map(|j| if self.acquired[j / 3] { x[j] - free[j] } else { 0.0 }).collect();
                if d.iter().any(|v| *v != 0.0) {
                    for r in 0..na {
                        for c in 0..na {
                            p[(r, c)] += d[r] * d[c];
                        }
                    }
                }
            }
        }
        if self.robot.check_q("state", &x).is_err() {
            // Only without clamping can readings push the estimate out of the model's domain;
            // the filter keeps its previous state.
            return Err(invalid("y", "readings that keep the estimate within the model's domain (tendon deviations within (-length, length]; clamp=True keeps it within the tendon limits)", "readings that leave it"));
        }

        // DetermineError on the posterior: smoothed residual of each measured active tip.
        let post = self.robot.frames(&x, false);
        let tips = self.robot.tips_from(&post);
        let a = self.settings.error_smoothing;
        for i in 0..self.n_active {
            let yi = &y[3 * i..3 * i + 3];
            if !matches!(readings[i], Reading::Accepted { .. }) {
                continue;
            }
            let e = Vector3::new(yi[0], yi[1], yi[2]) - tips[i];
            self.smoothed[i] = Some(match self.smoothed[i] {
                Some(s) => s * a + e * (1.0 - a),
                None => e,
            });
        }
        self.error = (0..self.n_active).map(|i| self.smoothed[i].map_or(f64::INFINITY, |s| s.norm())).fold(0.0, f64::max);
        let dt = self.settings.dt;
        // What the prediction moved the tendons by (the model's rates where identified).
        let commanded: Vec<f64> = modelled.unwrap_or(u).iter().map(|v| dt * v).collect();
        self.health.actuate(u, dt);
        let moved: Vec<f64> = x.iter().zip(&self.x).map(|(a, b)| a - b).collect();
        let spread: Vec<f64> = (0..x.len()).map(|j| p[(j, j)].max(0.0).sqrt()).collect();
        let stuck_before = self.health.stuck_tendons().to_vec();
        let reinit = self.health.update(y, readings, &commanded, &moved, &spread, innovation.as_ref(), self.ready);
        self.isolated(&mut p, &stuck_before);
        if let Some((offset, cov)) = self.health.take_correction() {
            self.take_back(&mut x, &mut p, &offset, &cov);
        }
        if reinit {
            // The gate has rejected one sensor's readings for too long. The estimate is not
            // trusted again until it has re-converged (the ready latch and the smoothed errors
            // restart).
            if self.settings.acquisition == Acquisition::Reacquire {
                // A fresh multistage pass from the current readings: widening P around the same
                // estimate would rebuild the same gate.
                self.reacquire(&mut x, &mut p, y);
            } else {
                // Gated (the behaviour before): widen the covariance of the active states, keep
                // the estimate and the active segments.
                let na = 3 * self.n_active;
                p.view_mut((0, 0), (na, na)).fill(0.0);
                for k in 0..na {
                    p[(k, k)] = self.settings.initial_covariance;
                }
            }
            self.ready = false;
            self.smoothed.iter_mut().for_each(|s| *s = None);
            self.stage_start = self.steps;
        }
        self.x = x;
        self.p = p;
        self.steps += 1;

        let dwelt = self.steps - self.stage_start >= self.min_dwell;
        let n = self.robot.n_segments();
        if self.error < self.settings.threshold && dwelt {
            // The estimate of the active segments has converged: their tips are gated from now on.
            self.acquired[..self.n_active].iter_mut().for_each(|a| *a = true);
            if self.n_active < n {
                self.join(y);
            } else if !self.ready {
                self.ready = true;
                self.ready_step = Some(self.steps);
            }
        }
        Ok(&self.x)
    }

    /// What the estimate does when the monitor has just found a column stuck: it had been
    /// predicted to move while it did not, and the updates had pushed the other columns to make
    /// up for it, so every active variance widens by the initial covariance (the readings then
    /// correct the estimate at once).
    fn isolated(&mut self, p: &mut DMatrix<f64>, stuck_before: &[bool]) {
        if self.health.stuck_tendons().iter().zip(stuck_before).any(|(now, before)| *now && !*before) {
            for j in 0..3 * self.n_active {
                p[(j, j)] += self.settings.initial_covariance;
            }
        }
    }

    /// Takes back the offset a named sensor bias left in the estimate (health.rs): the state less
    /// `offset`, the covariance plus that of the bias estimate. Not where the result would leave
    /// the model's domain (the estimate is then kept).
    fn take_back(&self, x: &mut [f64], p: &mut DMatrix<f64>, offset: &DVector<f64>, cov: &DMatrix<f64>) {
        let na = (3 * self.n_active).min(offset.len()).min(cov.nrows());
        let mut next: Vec<f64> = x.to_vec();
        for j in 0..na {
            next[j] -= offset[j];
        }
        if self.settings.clamp {
            self.robot.clamp_to_limits(&mut next);
        }
        if next.iter().any(|v| !v.is_finite()) || cov.iter().any(|v| !v.is_finite()) || self.robot.check_q("state", &next).is_err() {
            return;
        }
        x.copy_from_slice(&next);
        for r in 0..na {
            for c in 0..na {
                p[(r, c)] += cov[(r, c)];
            }
        }
    }

    /// The chi-square gate on segment `i`'s tip reading (0: not gated).
    fn gate_of(&self, i: usize) -> f64 {
        if self.settings.acquisition == Acquisition::Gated || self.acquired[i] {
            self.settings.outlier_gate
        } else {
            0.0
        }
    }

    /// Restarts acquisition after a lockout: the first segment (every segment for the plain
    /// filter) re-initialised from the readings `y` (InitState: the arc through its measured tip
    /// from the estimated base, in order from the base; straight: nominal), P reset to the initial
    /// covariance on them and zero elsewhere, no tip gated; the other segments join again one by
    /// one. Writes the state `x` and covariance `p` of the tick in progress.
    fn reacquire(&mut self, x: &mut [f64], p: &mut DMatrix<f64>, y: &[f64]) {
        let n = self.robot.n_segments();
        let n_active = if self.settings.all_segments { n } else { 1 };
        for i in 0..n_active {
            let yi = &y[3 * i..3 * i + 3];
            match self.settings.init_state {
                InitState::Arc if yi.iter().all(|v| v.is_finite()) => {
                    let frames = self.robot.frames(x, false);
                    let q = self.robot.arc_through(frames.base(i), i, &Vector3::new(yi[0], yi[1], yi[2]));
                    x[3 * i..3 * i + 3].copy_from_slice(&q);
                }
                InitState::Arc => {}
                InitState::Straight => x[3 * i..3 * i + 3].fill(0.0),
            }
        }
        if self.settings.clamp {
            self.robot.clamp_to_limits(x);
        }
        p.fill(0.0);
        for k in 0..3 * n_active {
            p[(k, k)] = self.settings.initial_covariance;
        }
        self.n_active = n_active;
        self.error = f64::INFINITY;
        self.acquired.iter_mut().for_each(|a| *a = false);
        self.join_steps = vec![self.steps; n_active];
    }

    /// Adds segment n+1 to the estimate (InitState + Initialize of Algorithm 1).
    fn join(&mut self, y: &[f64]) {
        let i = self.n_active;
        let yi = &y[3 * i..3 * i + 3];
        if self.settings.init_state == InitState::Arc && yi.iter().all(|v| v.is_finite()) {
            let frames = self.robot.frames(&self.x, false);
            let q = self.robot.arc_through(frames.base(i), i, &Vector3::new(yi[0], yi[1], yi[2]));
            self.x[3 * i..3 * i + 3].copy_from_slice(&q);
        }
        for k in 3 * i..3 * i + 3 {
            self.p[(k, k)] = self.settings.initial_covariance;
        }
        self.n_active += 1;
        self.smoothed[i] = None;
        self.stage_start = self.steps;
        self.join_steps.push(self.steps);
    }
}

/// The terms of an update with the accepted readings' rows `c` (m x na), noise `r` and
/// innovations `nu` on the prior `p`: S and the gain K (None when S is not positive definite).
fn innovation_terms(p: &DMatrix<f64>, c: &DMatrix<f64>, r: &DMatrix<f64>, nu: &DVector<f64>, na: usize, tips: Vec<usize>) -> Option<Innovation> {
    let pa = p.view((0, 0), (na, na)).into_owned();
    let pct = &pa * c.transpose();
    let s = c * &pct + r;
    let k = s.clone().cholesky()?.solve(&pct.transpose()).transpose();
    Some(Innovation { tips, c: c.clone(), s, nu: nu.clone(), k })
}

/// NIS and whitened innovation of each measured reading (3 rows of `c`/`nu` each) against its
/// own 3 x 3 block of `S = C P C^T + R`, for the health monitor.
fn innovation_stats(p: &DMatrix<f64>, c: &DMatrix<f64>, r: &DMatrix<f64>, nu: &DVector<f64>, na: usize) -> Vec<Reading> {
    let pa = p.view((0, 0), (na, na));
    (0..c.nrows() / 3)
        .map(|k| {
            let ck = c.rows(3 * k, 3);
            let sk = ck * pa * ck.transpose() + r.view((3 * k, 3 * k), (3, 3));
            let nk = nu.rows(3 * k, 3).into_owned();
            match nalgebra::Matrix3::from_fn(|i, j| sk[(i, j)]).cholesky() {
                Some(ch) => {
                    let l = ch.l();
                    let w = l.solve_lower_triangular(&nalgebra::Vector3::new(nk[0], nk[1], nk[2])).unwrap_or_default();
                    Reading::Accepted { nis: w.norm_squared(), white: [w[0], w[1], w[2]] }
                }
                None => Reading::Rejected,
            }
        })
        .collect()
}

/// The EKF update for D active states with all D/3 readings present, reading k gated at
/// `gates[k]` (0: not gated): returns None when a reading fails its gate (the general path then
/// drops it) or S is not positive definite.
fn fixed_update<const D: usize>(p: &DMatrix<f64>, c: &DMatrix<f64>, r: &DMatrix<f64>, nu: &DVector<f64>, gates: &[f64]) -> Option<(Vec<f64>, DMatrix<f64>)> {
    use nalgebra::{SMatrix, SVector};
    let pa = SMatrix::<f64, D, D>::from_fn(|i, j| p[(i, j)]);
    let c = SMatrix::<f64, D, D>::from_fn(|i, j| c[(i, j)]);
    let r = SMatrix::<f64, D, D>::from_fn(|i, j| r[(i, j)]);
    let nu = SVector::<f64, D>::from_fn(|i, _| nu[i]);
    let pct = pa * c.transpose();
    let s = c * pct + r;
    for (k, &gate) in gates.iter().enumerate().take(D / 3) {
        if gate > 0.0 {
            let sk = s.fixed_view::<3, 3>(3 * k, 3 * k).into_owned();
            let nk = nu.fixed_rows::<3>(3 * k).into_owned();
            if !sk.cholesky().is_some_and(|ch| nk.dot(&ch.solve(&nk)) <= gate) {
                return None;
            }
        }
    }
    let ch = s.cholesky()?;
    // K = P C^T S^-1  <=>  S K^T = C P.
    let k = ch.solve(&pct.transpose()).transpose();
    let dx = k * nu;
    // Joseph form: (I - KC) P (I - KC)^T + K R K^T, symmetrised.
    let ikc = SMatrix::<f64, D, D>::identity() - k * c;
    let pn = ikc * pa * ikc.transpose() + k * r * k.transpose();
    let pn = (pn + pn.transpose()) * 0.5;
    Some((dx.iter().copied().collect(), DMatrix::from_fn(D, D, |i, j| pn[(i, j)])))
}
