//! Fault isolation for the health monitor: which tendon column is stuck.
//!
//! A generalised likelihood ratio per column (a bank of fault signatures, as in Willsky and
//! Jones' GLR for jumps in linear systems). Were tendon j stuck, each tick the truth would miss
//! the commanded displacement `c_j` the filter predicted with: the prediction error gains
//! `-c_j e_j`, the update leaves `(I - K C)` of it, and the innovation shows `G = C F`, where the
//! signature `F` follows exactly these steps with the filter's own gains. Over the recent ticks
//! (exponential forgetting over `identify_window` ticks) the innovations are regressed on the
//! signature in the metric of their covariance S: `a = sum G^T S^-1 nu`, `b = sum G^T S^-1 G`, the
//! fraction of the commanded motion missing `theta = a / b` (1: stuck) and the statistic
//! `a^2 / b` (chi-square with 1 dof without the fault). Column j is stuck when the statistic
//! exceeds `identify_sigmas^2` and theta lies within `[stuck_fraction, 1 / stuck_fraction]`; a
//! biased sensor's innovations do not follow the commanded motion of any column, a lagging or
//! saturating actuator misses only part of it.
//!
//! Which tip sensor is biased, once some sensor's bias statistic flags: the filter spreads a
//! bias over the segments, so the flagged sensor need not be the biased one. The same kind of
//! bank per sensor i, for a constant offset b (3) on its readings from an onset on: the
//! innovations gain `G b` with `G = C F + E_i` (`E_i`: sensor i's rows), the update leaves
//! `F - K G`; the statistic `a^T B^-1 a` (`a = sum G^T S^-1 nu`, `B = sum G^T S^-1 G`, chi-square
//! with 3 dof without the bias) of the best of `BIAS_BANKS` staggered onsets within the last
//! `window` ticks names the sensor.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Staggered onsets of the sensor-bias banks.
pub const BIAS_BANKS: usize = 4;

/// How many times every other sensor's statistic the biased one's must be.
pub const BIAS_DOMINANCE: f64 = 2.0;

/// What one update of the filter did, for the signatures: the accepted readings' rows of C
/// (m x 3N), their innovation covariance S (m x m), innovations nu (m) and the gain K (3N x m);
/// `tips`: the sensor of each block of 3 rows.
#[derive(Debug, Clone)]
pub struct Innovation {
    pub tips: Vec<usize>,
    pub c: DMatrix<f64>,
    pub s: DMatrix<f64>,
    pub nu: DVector<f64>,
    pub k: DMatrix<f64>,
}

/// An update in whitened terms (`S = L L^T`), for banks of many signatures at once: a signature
/// F (3N x r) shows in the innovations as `G = C F`, whitened `Z = L^-1 G = Q F`; its
/// regression is `a = Z^T v`, `b = Z^T Z`, and the update leaves `F - K G = F - T Z` of it.
#[derive(Debug, Clone)]
pub struct Whitened {
    /// `L^-1` (m x m).
    pub linv: DMatrix<f64>,
    /// `Q = L^-1 C` (m x na).
    pub q: DMatrix<f64>,
    /// `v = L^-1 nu` (m).
    pub v: DVector<f64>,
    /// `T = K L` (na x m).
    pub t: DMatrix<f64>,
    /// The NIS `v^T v`.
    pub nis: f64,
}

impl Innovation {
    /// The whitened terms (None: S not positive definite, or the shapes disagree).
    pub fn whitened(&self) -> Option<Whitened> {
        let (m, na) = self.c.shape();
        if self.s.shape() != (m, m) || self.nu.len() != m || self.k.shape() != (na, m) {
            return None;
        }
        let l = self.s.clone().cholesky()?.unpack();
        let linv = l.solve_lower_triangular(&DMatrix::identity(m, m))?;
        let v = &linv * &self.nu;
        Some(Whitened { q: &linv * &self.c, nis: v.norm_squared(), v, t: &self.k * l, linv })
    }
}

/// The signature bank, one column per tendon.
#[derive(Debug, Clone, Default)]
pub struct Signatures {
    /// Per column: the posterior-error signature F (3N).
    f: Vec<DVector<f64>>,
    a: Vec<f64>,
    b: Vec<f64>,
}

/// The evidence of one column.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evidence {
    /// Fraction of the commanded motion missing (1: stuck, 0: follows).
    pub theta: f64,
    /// The likelihood-ratio statistic (chi-square, 1 dof, without the fault).
    pub statistic: f64,
}

impl Signatures {
    pub fn new(n3: usize) -> Self {
        Signatures { f: vec![DVector::zeros(n3); n3], a: vec![0.0; n3], b: vec![0.0; n3] }
    }

    /// Forgets every signature and sum.
    pub fn clear(&mut self) {
        let n3 = self.a.len();
        *self = Signatures::new(n3);
    }

    /// One tick: the commanded displacement `dt u` (3N) the filter predicted with (0 on columns
    /// it holds fixed), the update (None: no reading fused), forgetting over `window` ticks.
    pub fn step(&mut self, commanded: &[f64], update: Option<&Innovation>, window: usize) {
        let n3 = commanded.len();
        if self.a.len() != n3 {
            *self = Signatures::new(n3);
        }
        let keep = 1.0 - 1.0 / window as f64;
        let chol = update.and_then(|u| u.s.clone().cholesky());
        let s_inv_nu = match (update, &chol) {
            (Some(u), Some(ch)) => Some(ch.solve(&u.nu)),
            _ => None,
        };
        for j in 0..n3 {
            let f = &mut self.f[j];
            f[j] -= commanded[j];
            self.a[j] *= keep;
            self.b[j] *= keep;
            if let (Some(u), Some(ch), Some(w)) = (update, &chol, &s_inv_nu) {
                let na = u.c.ncols();
                let fa = f.rows(0, na).into_owned();
                let g = &u.c * &fa;
                self.a[j] += g.dot(w);
                self.b[j] += g.dot(&ch.solve(&g));
                let corr = &u.k * g;
                for r in 0..na {
                    f[r] -= corr[r];
                }
            }
        }
    }

    /// The evidence of column `j` (None without any signature yet).
    pub fn evidence(&self, j: usize) -> Option<Evidence> {
        let b = *self.b.get(j)?;
        (b > 0.0).then(|| Evidence { theta: self.a[j] / b, statistic: self.a[j] * self.a[j] / b })
    }

    /// The stuck column with the strongest evidence (see the module documentation).
    pub fn stuck(&self, sigmas: f64, fraction: f64) -> Option<usize> {
        self.strongest(fraction).filter(|(_, e)| e.statistic > sigmas * sigmas).map(|(j, _)| j)
    }

    /// The column whose missing fraction lies within `[fraction, 1 / fraction]` with the largest
    /// statistic, and its evidence.
    pub fn strongest(&self, fraction: f64) -> Option<(usize, Evidence)> {
        (0..self.a.len())
            .filter_map(|j| self.evidence(j).map(|e| (j, e)))
            .filter(|(_, e)| e.theta >= fraction && e.theta <= 1.0 / fraction)
            .max_by(|x, y| x.1.statistic.total_cmp(&y.1.statistic))
    }
}

#[derive(Debug, Clone)]
struct BiasBank {
    age: usize,
    f: DMatrix<f64>,
    a: Vector3<f64>,
    b: Matrix3<f64>,
}

/// The sensor-bias banks (see the module documentation).
#[derive(Debug, Clone, Default)]
pub struct BiasSignatures {
    /// Per sensor, [`BIAS_BANKS`] banks of staggered onsets.
    banks: Vec<Vec<BiasBank>>,
    window: usize,
}

impl BiasSignatures {
    pub fn new(n_sensors: usize, n3: usize, window: usize) -> Self {
        let window = window.max(BIAS_BANKS);
        let bank = |m: usize| BiasBank { age: m * window / BIAS_BANKS, f: DMatrix::zeros(n3, 3), a: Vector3::zeros(), b: Matrix3::zeros() };
        BiasSignatures { banks: (0..n_sensors).map(|_| (0..BIAS_BANKS).map(bank).collect()).collect(), window }
    }

    /// Forgets every bank.
    pub fn clear(&mut self) {
        let n3 = self.banks.first().and_then(|b| b.first()).map_or(0, |b| b.f.nrows());
        *self = BiasSignatures::new(self.banks.len(), n3, self.window);
    }

    /// One tick with the update (None: no reading fused).
    pub fn step(&mut self, update: Option<&Innovation>) {
        let chol = update.and_then(|u| u.s.clone().cholesky());
        let s_inv_nu = match (update, &chol) {
            (Some(u), Some(ch)) => Some(ch.solve(&u.nu)),
            _ => None,
        };
        for (i, banks) in self.banks.iter_mut().enumerate() {
            for bank in banks.iter_mut() {
                if bank.age >= self.window {
                    bank.age = 0;
                    bank.f.fill(0.0);
                    bank.a = Vector3::zeros();
                    bank.b = Matrix3::zeros();
                }
                bank.age += 1;
                let (Some(u), Some(ch), Some(w)) = (update, &chol, &s_inv_nu) else { continue };
                let na = u.c.ncols();
                if bank.f.nrows() < na {
                    continue;
                }
                let mut g = &u.c * bank.f.rows(0, na);
                if let Some(k) = u.tips.iter().position(|t| *t == i) {
                    for r in 0..3 {
                        g[(3 * k + r, r)] += 1.0;
                    }
                }
                let sg = ch.solve(&g);
                let a = g.transpose() * w;
                let b = g.transpose() * &sg;
                bank.a += Vector3::new(a[0], a[1], a[2]);
                bank.b += Matrix3::from_fn(|r, c| b[(r, c)]);
                let corr = &u.k * &g;
                for r in 0..na {
                    for c in 0..3 {
                        bank.f[(r, c)] -= corr[(r, c)];
                    }
                }
            }
        }
    }

    /// The bias statistic of sensor `i`: the best bank of at least half the window's age.
    pub fn statistic(&self, i: usize) -> f64 {
        self.banks.get(i).map_or(0.0, |banks| {
            banks.iter().filter(|b| 2 * b.age >= self.window).filter_map(|b| b.b.try_inverse().map(|inv| b.a.dot(&(inv * b.a)))).fold(0.0, f64::max)
        })
    }

    /// The largest statistic of any sensor.
    pub fn best(&self) -> f64 {
        (0..self.banks.len()).map(|i| self.statistic(i)).fold(0.0, f64::max)
    }

    /// The sensor whose statistic exceeds `limit` and [`BIAS_DOMINANCE`] times every other
    /// sensor's (None: no sensor stands out).
    pub fn biased(&self, limit: f64) -> Option<usize> {
        let stats: Vec<f64> = (0..self.banks.len()).map(|i| self.statistic(i)).collect();
        let (i, best) = stats.iter().copied().enumerate().max_by(|a, b| a.1.total_cmp(&b.1))?;
        let others = stats.iter().enumerate().filter(|(k, _)| *k != i).map(|(_, s)| *s).fold(0.0, f64::max);
        (best > limit && best > BIAS_DOMINANCE * others).then_some(i)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scalar-per-column toy filter: x (3), y = x + noise, fixed gain.
    fn run(stuck: Option<usize>, bias: Option<f64>) -> Option<usize> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
        let (sigma, gain) = (1e-3, 0.05);
        let cmd = [2e-4, -2e-4, 1e-4];
        let (mut truth, mut est) = ([0.0; 3], [0.0; 3]);
        let mut sig = Signatures::new(3);
        let c = DMatrix::identity(3, 3);
        let s = DMatrix::identity(3, 3) * (sigma * sigma / (1.0 - gain));
        let k = DMatrix::identity(3, 3) * gain;
        for t in 0..300 {
            for j in 0..3 {
                if Some(j) != stuck {
                    truth[j] += cmd[j];
                }
                est[j] += cmd[j];
            }
            let off = bias.filter(|_| t >= 150).unwrap_or(0.0);
            let nu = DVector::from_fn(3, |j, _| {
                truth[j]
                    + off
                    + sigma * {
                        let e: f64 = StandardNormal.sample(&mut rng);
                        e
                    }
                    - est[j]
            });
            for j in 0..3 {
                est[j] += gain * nu[j];
            }
            sig.step(&cmd, Some(&Innovation { tips: vec![0], c: c.clone(), s: s.clone(), nu, k: k.clone() }), 50);
            if let Some(j) = sig.stuck(8.0, 0.5) {
                return Some(j);
            }
        }
        None
    }

    #[test]
    fn the_stuck_column_is_named_and_a_healthy_or_biased_one_is_not() {
        assert_eq!(run(None, None), None);
        assert_eq!(run(Some(1), None), Some(1));
        assert_eq!(run(Some(0), None), Some(0));
        // A 5 mm step on every reading at tick 150.
        assert_eq!(run(None, Some(5e-3)), None);
    }

    /// The closed estimator on the default robot: truth moved by `u` except a stuck tendon,
    /// readings with 1 mm noise plus an optional bias on one tip from tick 150 on. Returns the
    /// tendons found stuck and the sensors excluded at the end.
    fn estimator_run(stuck: Option<usize>, bias: Option<(usize, [f64; 3])>) -> (Vec<bool>, Vec<bool>, bool) {
        use crate::estimation::{EkfSettings, MultistageEkf};
        use crate::kinematics::Robot;
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let robot = Robot::default_robot();
        let n3 = robot.n_tendons();
        let mut ekf = MultistageEkf::new(robot.clone(), EkfSettings::new(n3, 0.01, 1e-10, 1e-6, 2e-3), &vec![0.0; n3]).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let mut truth = vec![0.0; n3];
        let mut u = vec![0.0; n3];
        let mut trusted = true;
        for t in 0..500 {
            let tips = robot.tips(&truth).unwrap();
            let mut y: Vec<f64> = tips
                .iter()
                .flat_map(|p| (0..3).map(move |k| p[k]))
                .map(|v| {
                    v + 1e-3 * {
                        let e: f64 = StandardNormal.sample(&mut rng);
                        e
                    }
                })
                .collect();
            if let Some((i, b)) = bias.filter(|_| t >= 150) {
                (0..3).for_each(|k| y[3 * i + k] += b[k]);
            }
            ekf.step(&u, &y).unwrap();
            // Moving once ready: a slow sweep of every tendon (sums kept zero per segment).
            // A tendon found stuck is no longer commanded (as the supervisor does).
            let held = ekf.stuck_tendons().to_vec();
            u = if ekf.ready() {
                (0..n3).map(|j| if held[j] { 0.0 } else { 4e-3 * [1.0, -0.5, -0.5][j % 3] * (0.01 * t as f64 + j as f64).cos() }).collect()
            } else {
                vec![0.0; n3]
            };
            if t > 300 {
                trusted &= ekf.trusted();
            }
            for j in 0..n3 {
                if Some(j) != stuck {
                    truth[j] += 0.01 * u[j];
                }
            }
        }
        (ekf.stuck_tendons().to_vec(), ekf.health().excluded_sensors().to_vec(), trusted)
    }

    #[test]
    fn the_estimator_names_a_stuck_tendon_and_not_a_biased_sensor() {
        for j in [1, 4, 6] {
            let (stuck, _, trusted) = estimator_run(Some(j), None);
            let named: Vec<usize> = (0..stuck.len()).filter(|&k| stuck[k]).collect();
            assert_eq!(named, vec![j], "stuck tendon {j}");
            assert!(trusted, "stuck tendon {j}: the isolated fault keeps the estimate trusted");
        }
        let (stuck, _, _) = estimator_run(None, None);
        assert!(stuck.iter().all(|s| !s), "fault-free: {stuck:?}");
        let (stuck, _, _) = estimator_run(None, Some((2, [5e-3, 0.0, 0.0])));
        assert!(stuck.iter().all(|s| !s), "a biased sensor named a stuck tendon: {stuck:?}");
    }
}
