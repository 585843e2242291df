//! A bias the filter absorbs: banks per sensor and per onset tick (the health monitor's onset
//! test, health.rs).
//!
//! With as many states as readings (3 tendons per segment, one tip sensor per segment) a
//! constant offset on one sensor is a state the filter can move to, and it does within a few
//! ticks, so the window's mean innovation stays small and the staggered onsets of
//! [`super::isolation::BiasSignatures`] miss the transient. [`BiasOnsets`] keeps the same bank
//! (signature `F`, innovations `G = C F + E_i`, the update leaving `F - K G`; `a = sum G^T S^-1
//! nu`, `B = sum G^T S^-1 G`) for every onset tick within the last `span` ticks: the bank whose
//! onset is the bias's gathers the transient and what the motion shows after it, gives the bias
//! estimate `B^-1 a` and what it left in the estimate (`-F b`, for the estimator to take back),
//! and the residual (the innovations' NIS less the statistic, per degree of freedom) that says
//! whether the offset explains everything but the noise.
//!
//! Cost: one bank per onset is `span` banks per sensor, each a few products of the state's size
//! per tick. The banks share everything but their `F`: in the update's whitened terms
//! ([`Innovation::whitened`], `S = L L^T`) a bank's innovations are `Z = Q F + L^-1 E_i`, its
//! sums `a += Z^T v` and `B += Z^T Z`, and the update leaves `F - T Z` of it. So the `F` of all
//! sensors and onsets lie side by side in one matrix and a tick is two matrix products over
//! it, with no allocation per bank: the same algebra as a bank at a time, to rounding.

use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

use super::isolation::Innovation;

/// The fit of a bias on one sensor from one onset on.
#[derive(Debug, Clone, PartialEq)]
pub struct BiasFit {
    /// The sensor.
    pub sensor: usize,
    /// The likelihood-ratio statistic (chi-square, 3 dof, without a bias).
    pub statistic: f64,
    /// Ticks since the onset.
    pub age: usize,
    /// What the bias leaves unexplained: the innovations' NIS since the onset less the
    /// statistic, per degree of freedom left (chi-square over its dof, mean 1, when the bias
    /// explains everything but the noise).
    pub residual: f64,
    /// Those degrees of freedom.
    pub dof: usize,
    /// The largest statistic of an onset at least `lead` ticks before this one (the argument of
    /// [`BiasOnsets::best`]); None where the banks do not reach that far back. A bias that
    /// starts at its onset fits the earlier onsets badly (their signature has the filter absorb
    /// it before it was there); a mean the innovations had all along (a filter still
    /// converging) fits the earliest onset best.
    pub earlier: Option<f64>,
    /// The onset's slot.
    slot: usize,
}

/// A bank per sensor and per onset within the last `span` ticks (one onset per tick); see the
/// module documentation. The onsets lie in a ring of `span` slots shared by every sensor.
#[derive(Debug, Clone)]
pub struct BiasOnsets {
    n_sensors: usize,
    n3: usize,
    span: usize,
    /// The signatures side by side: sensor i's onset in slot s in columns 3 (i span + s) + 0..3
    /// (n3 x 3 N span), so that one product per tick covers every bank.
    f: DMatrix<f64>,
    /// Per sensor and slot (index i span + s): the regression's sums.
    a: Vec<Vector3<f64>>,
    b: Vec<Matrix3<f64>>,
    /// Per slot: the innovations' NIS since the onset and their degrees of freedom.
    nis: Vec<f64>,
    dof: Vec<usize>,
    /// Per slot: ticks since its onset (None: no onset in it yet).
    age: Vec<Option<usize>>,
    /// The slot the next onset takes (the oldest).
    next: usize,
    /// Scratch: the whitened signatures `Z` (m x 3 N span, m up to n3).
    z: DMatrix<f64>,
}

impl BiasOnsets {
    pub fn new(n_sensors: usize, n3: usize, span: usize) -> Self {
        let span = span.max(1);
        let banks = n_sensors * span;
        BiasOnsets {
            n_sensors,
            n3,
            span,
            f: DMatrix::zeros(n3, 3 * banks),
            a: vec![Vector3::zeros(); banks],
            b: vec![Matrix3::zeros(); banks],
            nis: vec![0.0; span],
            dof: vec![0; span],
            age: vec![None; span],
            next: 0,
            z: DMatrix::zeros(n3, 3 * banks),
        }
    }

    /// Forgets every bank.
    pub fn clear(&mut self) {
        self.age.iter_mut().for_each(|a| *a = None);
        self.next = 0;
    }

    /// One tick with the update (None: no reading fused): a bank with this tick as its onset
    /// takes the oldest one's slot, and every bank takes in the update.
    pub fn step(&mut self, update: Option<&Innovation>) {
        let (span, n_sensors) = (self.span, self.n_sensors);
        let j = self.next;
        self.next = (j + 1) % span;
        for i in 0..n_sensors {
            self.f.columns_mut(3 * (i * span + j), 3).fill(0.0);
            self.a[i * span + j] = Vector3::zeros();
            self.b[i * span + j] = Matrix3::zeros();
        }
        self.nis[j] = 0.0;
        self.dof[j] = 0;
        self.age[j] = Some(0);
        self.age.iter_mut().flatten().for_each(|a| *a += 1);
        let Some(u) = update else { return };
        let Some(w) = u.whitened().filter(|w| w.q.ncols() <= self.n3 && w.q.nrows() <= self.n3) else { return };
        let (m, na) = w.q.shape();
        // Z = Q F, plus L^-1 E_i on the columns of the sensors fused this tick.
        let mut z = self.z.rows_mut(0, m);
        z.gemm(1.0, &w.q, &self.f.rows(0, na), 0.0);
        for (blk, &i) in u.tips.iter().enumerate().filter(|(blk, i)| **i < n_sensors && 3 * blk + 3 <= m) {
            for s in 0..span {
                for c in 0..3 {
                    let mut zc = z.column_mut(3 * (i * span + s) + c);
                    zc += w.linv.column(3 * blk + c);
                }
            }
        }
        // a += Z^T v, B += Z^T Z per bank (independent sums per entry; Z column-major).
        let rows = self.z.nrows();
        let zs = self.z.as_slice();
        let v = w.v.as_slice();
        for s in (0..span).filter(|s| self.age[*s].is_some()) {
            for i in 0..n_sensors {
                let bank = i * span + s;
                let col = |c: usize| &zs[(3 * bank + c) * rows..(3 * bank + c) * rows + m];
                let (z0, z1, z2) = (col(0), col(1), col(2));
                let (mut a, mut b) = ([0.0f64; 3], [0.0f64; 6]);
                for r in 0..m {
                    let (x0, x1, x2) = (z0[r], z1[r], z2[r]);
                    a[0] += x0 * v[r];
                    a[1] += x1 * v[r];
                    a[2] += x2 * v[r];
                    b[0] += x0 * x0;
                    b[1] += x0 * x1;
                    b[2] += x0 * x2;
                    b[3] += x1 * x1;
                    b[4] += x1 * x2;
                    b[5] += x2 * x2;
                }
                self.a[bank] += Vector3::new(a[0], a[1], a[2]);
                self.b[bank] += Matrix3::new(b[0], b[1], b[2], b[1], b[3], b[4], b[2], b[4], b[5]);
            }
            self.nis[s] += w.nis;
            self.dof[s] += m;
        }
        // F <- F - T Z: what the update leaves of the bias in the estimate.
        self.f.rows_mut(0, na).gemm(-1.0, &w.t, &self.z.rows(0, m), 1.0);
    }

    /// Sensor `i`'s bank in slot `s`: its statistic `a^T B^-1 a`, bias estimate `B^-1 a` and
    /// the estimate's covariance `B^-1` (None: no onset in the slot or B singular).
    fn fit(&self, i: usize, s: usize) -> Option<(f64, Vector3<f64>, Matrix3<f64>)> {
        self.age[s]?;
        let bank = i * self.span + s;
        let inv = self.b[bank].try_inverse()?;
        let bias = inv * self.a[bank];
        Some((self.a[bank].dot(&bias), bias, inv))
    }

    /// Sensor `i`'s best fit over the onsets at least `min_age` ticks old, with the largest
    /// statistic of the onsets at least `lead` ticks before it ([`BiasFit::earlier`]).
    pub fn best(&self, i: usize, min_age: usize, lead: usize) -> Option<BiasFit> {
        if i >= self.n_sensors {
            return None;
        }
        let stats: Vec<Option<(usize, f64)>> = (0..self.span).map(|s| Some((self.age[s]?, self.fit(i, s)?.0))).collect();
        let (slot, (age, statistic)) =
            stats.iter().enumerate().filter_map(|(s, x)| x.map(|x| (s, x))).filter(|(_, (a, _))| *a >= min_age).max_by(|x, y| x.1 .1.total_cmp(&y.1 .1))?;
        let reach = self.age.iter().flatten().any(|a| *a >= age + lead);
        let earlier = reach.then(|| stats.iter().flatten().filter(|(a, _)| *a >= age + lead).map(|(_, st)| *st).fold(0.0, f64::max));
        let dof = self.dof[slot].saturating_sub(3).max(1);
        let residual = (self.nis[slot] - statistic) / dof as f64;
        Some(BiasFit { sensor: i, statistic, age, residual, dof, earlier, slot })
    }

    /// What the bias of `fit` left in the estimate, `-F b` (3N), and that offset's covariance
    /// `F B^-1 F^T` (3N x 3N), for the estimator to take back (None: B singular).
    pub fn correction(&self, fit: &BiasFit) -> Option<(DVector<f64>, DMatrix<f64>)> {
        let (_, bias, inv) = self.fit(fit.sensor, fit.slot)?;
        let f = self.f.columns(3 * (fit.sensor * self.span + fit.slot), 3);
        Some((-(f * bias), f * inv * f.transpose()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The banks one onset at a time, as the signature's definition reads (F, G = C F + E_i,
    /// a += G^T S^-1 nu, B += G^T S^-1 G, F -= K G): the shared products must give the same.
    #[test]
    fn the_shared_products_are_the_banks_one_at_a_time() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (n3, span) = (9, 7);
        let mut onsets = BiasOnsets::new(3, n3, span);
        // Reference banks of sensor 1: (age, F, a, B).
        type Bank = (usize, DMatrix<f64>, Vector3<f64>, Matrix3<f64>);
        let mut reference: Vec<Bank> = Vec::new();
        for t in 0..20 {
            // Sensor 0 missing on some ticks (only sensors 1 and 2 fused then).
            let tips: Vec<usize> = if t % 3 == 0 { vec![1, 2] } else { vec![0, 1, 2] };
            let m = 3 * tips.len();
            let c = DMatrix::from_fn(m, n3, |_, _| rng.random_range(-1.0..1.0));
            let a0 = DMatrix::from_fn(m, m, |_, _| rng.random_range(-1.0..1.0));
            let s = &a0 * a0.transpose() + DMatrix::identity(m, m);
            let nu = DVector::from_fn(m, |_, _| rng.random_range(-1.0..1.0));
            let k = DMatrix::from_fn(n3, m, |_, _| rng.random_range(-0.2..0.2));
            let u = Innovation { tips: tips.clone(), c: c.clone(), s: s.clone(), nu: nu.clone(), k: k.clone() };
            onsets.step(Some(&u));
            reference.push((0, DMatrix::zeros(n3, 3), Vector3::zeros(), Matrix3::zeros()));
            if reference.len() > span {
                reference.remove(0);
            }
            let ch = s.clone().cholesky().unwrap();
            let w = ch.solve(&nu);
            for (age, f, a, b) in &mut reference {
                *age += 1;
                let mut g = &c * &*f;
                if let Some(kk) = tips.iter().position(|x| *x == 1) {
                    for r in 0..3 {
                        g[(3 * kk + r, r)] += 1.0;
                    }
                }
                let ga = g.transpose() * &w;
                let gb = g.transpose() * ch.solve(&g);
                *a += Vector3::new(ga[0], ga[1], ga[2]);
                *b += Matrix3::from_fn(|r, cc| gb[(r, cc)]);
                *f -= &k * &g;
            }
        }
        for (age, f, a, b) in &reference {
            let s = (0..span).find(|s| onsets.age[*s] == Some(*age)).expect("an onset of that age");
            let bank = span + s;
            assert!((onsets.f.columns(3 * bank, 3) - f).amax() < 1e-9 * (1.0 + f.amax()), "F, age {age}");
            assert!((onsets.a[bank] - a).amax() < 1e-9 * (1.0 + a.amax()), "a, age {age}");
            assert!((onsets.b[bank] - b).amax() < 1e-9 * (1.0 + b.amax()), "B, age {age}");
        }
        // The earlier onsets' statistic exists only where the banks reach that far back.
        let fit = onsets.best(1, 2, 3).expect("a fit");
        assert_eq!(fit.earlier.is_some(), fit.age + 3 <= span, "age {}", fit.age);
        assert!(onsets.best(1, 2, span).is_some_and(|f| f.earlier.is_none()));
        let young = onsets.best(1, 1, 5).expect("a fit");
        assert!(young.earlier.is_some() || young.age + 5 > span);
    }

    /// A toy filter with as many states as readings (x (9), three sensors reading 3 states
    /// each through a rotation that turns by `turn` rad per tick, as a moving robot's Jacobian
    /// does; a fixed gain that absorbs an offset within a few ticks). `offset`: tick -> what
    /// sensor 1's readings are off by along x. Returns sensor 1's best fit at the end (onsets at
    /// least 10 ticks old, the earlier ones at least 10 before).
    fn toy(ticks: usize, turn: f64, offset: impl Fn(usize) -> f64) -> Option<BiasFit> {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
        let (sigma, gain) = (1e-3, 0.1);
        let mut onsets = BiasOnsets::new(3, 9, 50);
        let mut est = DVector::<f64>::zeros(9);
        let s = DMatrix::identity(9, 9) * (sigma * sigma / (1.0 - gain));
        for t in 0..ticks {
            let (sn, cs) = (turn * t as f64).sin_cos();
            let r = nalgebra::Matrix3::new(cs, -sn, 0.0, sn, cs, 0.0, 0.0, 0.0, 1.0);
            let mut c = DMatrix::zeros(9, 9);
            for b in 0..3 {
                c.view_mut((3 * b, 3 * b), (3, 3)).copy_from(&r);
            }
            let noise = DVector::from_fn(9, |_, _| {
                let e: f64 = StandardNormal.sample(&mut rng);
                sigma * e
            });
            let mut nu = noise - &c * &est;
            nu[3] += offset(t);
            let k = c.transpose() * gain;
            est += &k * &nu;
            onsets.step(Some(&Innovation { tips: vec![0, 1, 2], c, s: s.clone(), nu, k }));
        }
        onsets.best(1, 10, 10)
    }

    #[test]
    fn a_bias_from_its_onset_on_is_located_and_an_offset_older_than_the_banks_is_not() {
        // 5 mm from tick 100 on, 15 ticks back: its onset's bank beats every earlier one
        // (measured: 127 against 44).
        let f = toy(115, 0.05, |t| if t >= 100 { 5e-3 } else { 0.0 }).expect("a fit");
        let earlier = f.earlier.expect("the banks reach 10 ticks before the onset");
        assert!(f.statistic > 100.0 && f.statistic - earlier > 25.0, "{f:?}");
        assert!((14..=16).contains(&f.age), "{f:?}");
        // The same offset from the first tick on, 100 ticks later: what the turning readings
        // show of it now is a mean every onset in the window fits, the oldest ones best (the
        // innovations of a filter still converging look alike); none stands out (measured: the
        // oldest onset best, 188, with none before it in the window).
        let f = toy(200, 0.05, |_| 5e-3).expect("a fit");
        assert!(f.statistic > 100.0, "{f:?}");
        assert!(f.earlier.is_none_or(|e| f.statistic - e <= 25.0), "{f:?}");
    }
}
