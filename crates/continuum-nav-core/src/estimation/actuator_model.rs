//! An actuator model identified online: first-order lag and rate saturation of the tendons.
//!
//! The plant may not apply the commanded rate `u` at once: a first-order actuator follows it with
//! a time constant `tau` (`a += alpha (clamp(u, -cap, cap) - a)`, `alpha = 1 - exp(-dt / tau)`,
//! the same for every tendon), a saturating one at most `cap` \[m/s\]. Were the plant such a
//! model, each tick the truth would miss the displacement `dt (v - a)` of the rates `v` the
//! filter predicted with. As for a stuck column ([`super::isolation`]), that miss is followed
//! through the filter's own gains to the innovations it would cause (the signature `G = C F`),
//! and the innovations are regressed on it over the health window (exponential forgetting): the
//! fraction `theta = a / b` of the model's miss the innovations show (1: the model is the
//! plant) and the statistic `a^2 / b` (chi-square with 1 dof without it). One signature per
//! candidate of a grid over `(tau, cap)` ([`LAG_GRID`] x [`CAP_GRID`]); the candidate with the
//! largest statistic above `identify_sigmas`^2, theta within `[stuck_fraction, 1/stuck_fraction]`,
//! named `identify_ticks` ticks in a row, becomes the model the filter predicts with (and the
//! bank starts again relative to it, so a better candidate can replace it later).
//!
//! Without a model identified the filter predicts with `u` itself, exactly as before: the bank
//! only watches.

use nalgebra::DMatrix;

use super::isolation::Innovation;

/// Candidate lag time constants \[s\] (0: no lag).
pub const LAG_GRID: [f64; 9] = [0.0, 0.02, 0.04, 0.07, 0.1, 0.14, 0.2, 0.3, 0.5];
/// Candidate rate caps \[m/s\] (infinite: no saturation).
pub const CAP_GRID: [f64; 7] = [f64::INFINITY, 0.004, 0.006, 0.008, 0.01, 0.0125, 0.015];

/// An actuator model: lag time constant \[s\] and rate cap \[m/s\], with its applied rates.
#[derive(Debug, Clone, PartialEq)]
pub struct ActuatorModel {
    pub tau: f64,
    pub cap: f64,
    /// The rates the model applies (3N) \[m/s\].
    rate: Vec<f64>,
}

impl ActuatorModel {
    fn new(tau: f64, cap: f64, n3: usize) -> Self {
        ActuatorModel { tau, cap, rate: vec![0.0; n3] }
    }

    /// One tick with the commanded rates `u` and the columns held fixed (`stuck`, rate 0).
    fn step(&mut self, u: &[f64], stuck: &[bool], dt: f64) {
        let alpha = if self.tau > 0.0 { 1.0 - (-dt / self.tau).exp() } else { 1.0 };
        for (j, (a, &c)) in self.rate.iter_mut().zip(u).enumerate() {
            let target = if stuck.get(j).copied().unwrap_or(false) { 0.0 } else { c.clamp(-self.cap, self.cap) };
            *a = if alpha == 1.0 { target } else { *a + alpha * (target - *a) };
        }
    }

    /// The rates applied this tick (3N) \[m/s\].
    pub fn rate(&self) -> &[f64] {
        &self.rate
    }
}

#[derive(Debug, Clone)]
struct Candidate {
    model: ActuatorModel,
    a: f64,
    b: f64,
}

/// The candidates' regression and the model identified (see the module documentation).
#[derive(Debug, Clone, Default)]
pub struct ActuatorFit {
    candidates: Vec<Candidate>,
    /// The candidates' signatures side by side (3N x candidates): one product per tick covers
    /// them all.
    f: DMatrix<f64>,
    /// The model the filter predicts with (None: the commanded rates).
    model: Option<ActuatorModel>,
    /// The candidate named and for how many ticks in a row.
    streak: Option<(usize, usize)>,
    /// The rates the filter predicted with this tick.
    predicted: Vec<f64>,
}

impl ActuatorFit {
    pub fn new(n3: usize) -> Self {
        let mut candidates = Vec::new();
        for &tau in &LAG_GRID {
            for &cap in &CAP_GRID {
                if tau > 0.0 || cap.is_finite() {
                    candidates.push(Candidate { model: ActuatorModel::new(tau, cap, n3), a: 0.0, b: 0.0 });
                }
            }
        }
        let f = DMatrix::zeros(n3, candidates.len());
        ActuatorFit { candidates, f, model: None, streak: None, predicted: vec![0.0; n3] }
    }

    /// The model identified (None: none, the filter predicts with the commanded rates).
    pub fn model(&self) -> Option<&ActuatorModel> {
        self.model.as_ref()
    }

    /// Forgets the model and the evidence.
    pub fn clear(&mut self) {
        let n3 = self.predicted.len();
        *self = ActuatorFit::new(n3);
    }

    /// Forgets the evidence (the model stays).
    pub fn forget(&mut self) {
        self.f.fill(0.0);
        for c in &mut self.candidates {
            c.a = 0.0;
            c.b = 0.0;
        }
        self.streak = None;
    }

    /// The rates the model would apply for the commanded `u` this tick, without stepping it
    /// (None without a model).
    pub fn peek(&self, u: &[f64], stuck: &[bool], dt: f64) -> Option<Vec<f64>> {
        self.model.as_ref().map(|m| {
            let mut m = m.clone();
            m.step(u, stuck, dt);
            m.rate
        })
    }

    /// The prediction's part of a tick: the commanded rates `u` (3N) over the last tick, the
    /// columns held fixed. Steps every candidate (and the model); returns the model's rates
    /// (None without a model: the filter predicts with `u`).
    pub fn command(&mut self, u: &[f64], stuck: &[bool], dt: f64) -> Option<&[f64]> {
        for c in &mut self.candidates {
            c.model.step(u, stuck, dt);
        }
        match &mut self.model {
            Some(m) => {
                m.step(u, stuck, dt);
                self.predicted.clone_from(&m.rate);
                Some(&m.rate)
            }
            None => {
                self.predicted.clear();
                self.predicted.extend(u.iter().zip(stuck).map(|(v, s)| if *s { 0.0 } else { *v }));
                None
            }
        }
    }

    /// The update's part of a tick (None: no reading fused), forgetting over `window` ticks;
    /// identifies a model per the module documentation. Returns whether the model changed.
    pub fn step(&mut self, update: Option<&Innovation>, dt: f64, window: usize, sigmas: f64, fraction: f64, ticks: usize) -> bool {
        self.observe(update, dt, window);
        let best = (0..self.candidates.len())
            .filter_map(|k| {
                let c = &self.candidates[k];
                (c.b > 0.0).then(|| (k, c.a / c.b, c.a * c.a / c.b))
            })
            .filter(|(_, theta, stat)| *stat > sigmas * sigmas && *theta >= fraction && *theta <= 1.0 / fraction)
            // Ties (a cap no command reaches changes nothing) go to the simpler model, listed first.
            .reduce(|x, y| if y.2 > x.2 { y } else { x })
            .map(|(k, ..)| k);
        self.streak = match (best, self.streak) {
            (Some(k), Some((j, n))) if k == j => Some((k, n + 1)),
            (Some(k), _) => Some((k, 1)),
            (None, _) => None,
        };
        match self.streak {
            Some((k, n)) if n >= ticks => {
                self.model = Some(self.candidates[k].model.clone());
                self.forget();
                true
            }
            _ => false,
        }
    }

    /// The largest statistic of a candidate whose fraction lies within `[fraction, 1 /
    /// fraction]` (0: none): how well the best actuator model explains the innovations.
    pub fn best_statistic(&self, fraction: f64) -> f64 {
        self.candidates.iter().filter(|c| c.b > 0.0 && c.a / c.b >= fraction && c.a / c.b <= 1.0 / fraction).map(|c| c.a * c.a / c.b).fold(0.0, f64::max)
    }

    /// One tick of the candidates' regressions (what [`ActuatorFit::step`] does before naming a
    /// model): the innovations regressed on each candidate's signature, memory `window`. One
    /// candidate at a time, as the model the filter predicts with was always identified.
    pub fn observe(&mut self, update: Option<&Innovation>, dt: f64, window: usize) {
        let keep = 1.0 - 1.0 / window as f64;
        let chol = update.and_then(|u| u.s.clone().cholesky());
        let s_inv_nu = match (update, &chol) {
            (Some(u), Some(ch)) => Some(ch.solve(&u.nu)),
            _ => None,
        };
        for (k, c) in self.candidates.iter_mut().enumerate() {
            let mut f = self.f.column_mut(k);
            for (j, f) in f.iter_mut().enumerate() {
                *f -= dt * (self.predicted[j] - c.model.rate[j]);
            }
            c.a *= keep;
            c.b *= keep;
            if let (Some(u), Some(ch), Some(w)) = (update, &chol, &s_inv_nu) {
                let na = u.c.ncols();
                let g = &u.c * f.rows(0, na);
                c.a += g.dot(w);
                c.b += g.dot(&ch.solve(&g));
                let corr = &u.k * g;
                for r in 0..na {
                    f[r] -= corr[r];
                }
            }
        }
    }

    /// The same regressions for every candidate at once in the update's whitened terms (`Z = Q
    /// F`, `a += Z^T v`, `b += |Z|^2` per column, `F -= T Z`): the same algebra to rounding, at
    /// a fraction of the cost, for the models only watched as the alternative to a sensor bias
    /// (health.rs); the model the filter predicts with keeps [`ActuatorFit::observe`]'s sums.
    pub fn observe_all(&mut self, update: Option<&Innovation>, dt: f64, window: usize) {
        let keep = 1.0 - 1.0 / window as f64;
        for (k, c) in self.candidates.iter_mut().enumerate() {
            for (j, f) in self.f.column_mut(k).iter_mut().enumerate() {
                *f -= dt * (self.predicted[j] - c.model.rate[j]);
            }
            c.a *= keep;
            c.b *= keep;
        }
        let Some(w) = update.and_then(Innovation::whitened) else { return };
        let na = w.q.ncols();
        if na > self.f.nrows() {
            return;
        }
        let z = &w.q * self.f.rows(0, na);
        let zv = z.tr_mul(&w.v);
        for (k, c) in self.candidates.iter_mut().enumerate() {
            c.a += zv[k];
            c.b += z.column(k).norm_squared();
        }
        self.f.rows_mut(0, na).gemm(-1.0, &w.t, &z, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// A toy filter: x (3), y = x + noise, fixed gain; the truth applies the rates of a lagging
    /// (time constant `tau`) actuator capped at `cap`; the filter predicts with the fit's model.
    fn run(tau: f64, cap: f64) -> Option<(f64, f64)> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (sigma, gain, dt) = (1e-3, 0.05, 0.01);
        let mut truth_act = ActuatorModel::new(tau, cap, 3);
        let (mut truth, mut est) = ([0.0; 3], [0.0; 3]);
        let mut fit = ActuatorFit::new(3);
        let c = DMatrix::identity(3, 3);
        let s = DMatrix::identity(3, 3) * (sigma * sigma / (1.0 - gain));
        let k = DMatrix::identity(3, 3) * gain;
        let stuck = [false; 3];
        for t in 0..1500 {
            // Commands that change every 0.3 s (the steps show a lag), up to 15 mm/s.
            let phase = (t / 30) as f64;
            let u: Vec<f64> = (0..3).map(|j| 0.015 * (1.7 * phase + 2.1 * j as f64).sin()).collect();
            truth_act.step(&u, &stuck, dt);
            let v = fit.command(&u, &stuck, dt).map_or_else(|| u.clone(), |r| r.to_vec());
            for j in 0..3 {
                truth[j] += dt * truth_act.rate[j];
                est[j] += dt * v[j];
            }
            let nu = DVector::from_fn(3, |j, _| {
                let e: f64 = StandardNormal.sample(&mut rng);
                truth[j] + sigma * e - est[j]
            });
            for j in 0..3 {
                est[j] += gain * nu[j];
            }
            fit.step(Some(&Innovation { tips: vec![0], c: c.clone(), s: s.clone(), nu, k: k.clone() }), dt, 200, 8.0, 0.6, 10);
        }
        fit.model().map(|m| (m.tau, m.cap))
    }

    #[test]
    fn a_simulated_lag_or_cap_is_recovered_and_none_is_identified_without() {
        // No lag, no cap: no model (the filter predicts with the commands, as before).
        assert_eq!(run(0.0, f64::INFINITY), None);
        // A lag of 0.1 s: recovered within one grid step (0.07..0.14 s), no cap.
        let (tau, cap) = run(0.1, f64::INFINITY).expect("lag 0.1 s not identified");
        assert!((0.07..=0.14).contains(&tau) && cap.is_infinite(), "tau {tau}, cap {cap}");
        // A lag of 0.2 s: within 0.14..0.3 s.
        let (tau, _) = run(0.2, f64::INFINITY).expect("lag 0.2 s not identified");
        assert!((0.14..=0.3).contains(&tau), "tau {tau}");
        // A cap of 10 mm/s on commands up to 15 mm/s: within 8..12.5 mm/s, lag below 0.04 s.
        let (tau, cap) = run(0.0, 0.01).expect("cap 10 mm/s not identified");
        assert!((0.008..=0.0125).contains(&cap) && tau <= 0.04, "tau {tau}, cap {cap}");
    }
}
