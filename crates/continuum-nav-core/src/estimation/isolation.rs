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

use nalgebra::{DMatrix, DVector};

/// What one update of the filter did, for the signatures: the accepted readings' rows of C
/// (m x 3N), their innovation covariance S (m x m), innovations nu (m) and the gain K (3N x m).
#[derive(Debug, Clone)]
pub struct Innovation {
    pub c: DMatrix<f64>,
    pub s: DMatrix<f64>,
    pub nu: DVector<f64>,
    pub k: DMatrix<f64>,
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
        (0..self.a.len())
            .filter_map(|j| self.evidence(j).map(|e| (j, e)))
            .filter(|(_, e)| e.statistic > sigmas * sigmas && e.theta >= fraction && e.theta <= 1.0 / fraction)
            .max_by(|x, y| x.1.statistic.total_cmp(&y.1.statistic))
            .map(|(j, _)| j)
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
            let off = if bias.is_some() && t >= 150 { bias.unwrap() } else { 0.0 };
            let nu = DVector::from_fn(3, |j, _| truth[j] + off + sigma * { let e: f64 = StandardNormal.sample(&mut rng); e } - est[j]);
            for j in 0..3 {
                est[j] += gain * nu[j];
            }
            sig.step(&cmd, Some(&Innovation { c: c.clone(), s: s.clone(), nu, k: k.clone() }), 50);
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
}
