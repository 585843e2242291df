//! Shooting for the rod's equilibrium: the unknown base wrench and the tendon tensions, found by
//! Levenberg-Marquardt on the tip's boundary conditions and the tension law.
//!
//! Unknowns `x = [F(0) (3) [N], M(0)/l (3) [N], tau (3N) [N]]` (l: the rod's length, so that
//! every unknown and residual is in newtons), or with the tensions before the law's clip in
//! place of `tau` ([`TendonUnknowns`]). Residuals: the tip wrench against the tip load
//! (`F(L) - F_tip`, `(M(L) - M_tip)/l`, zero for a free tip) and per tendon
//! `tau_k - clip(pretension + gain (l_k - l_cmd_k), 0, max)` at the tendon's measured path
//! length `l_k` (or `tau_k - tau_fixed_k`). The integration is the smooth map `G(F(0), M(0)/l, tau) = [F(L), M(L)/l, l_k]`;
//! its Jacobian is taken by forward differences and then kept up to date by Broyden's rank-1
//! updates (across ticks too, so that a warm-started tick costs a few integrations), and the
//! clip's slope enters the residual's Jacobian exactly. Each tick starts from a predictor (the
//! last change of the solution, scaled by how much of the last command change repeats). A
//! rejected or slow step raises the damping; two in a row, or a solve of more than 3 steps,
//! refresh the Jacobian by differences.

use nalgebra::{DMatrix, DVector, Vector3, Vector6};

use continuum_nav_core::{Error, Result};

use super::model::{Integration, RodModel};

/// How the tendon tensions are set.
#[derive(Debug, Clone, Copy)]
pub enum TensionLaw<'a> {
    /// Given tensions (3N) \[N\].
    Fixed(&'a [f64]),
    /// The tendon-length controller:
    /// `tau_k = clip(pretension + gain (l_k - commanded_k), 0, max)`, `l_k` the tendon's path
    /// length on the rod \[m\], `commanded` (3N) \[m\], `gain` \[N/m\], `pretension`, `max` \[N\];
    /// the clip's corners rounded over [`KINK_BAND`] (C1; the law moves by at most a quarter of
    /// the band there).
    Controller { commanded: &'a [f64], gain: f64, pretension: f64, max: f64 },
}

/// What stands for a tendon among the shooting's unknowns.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum TendonUnknowns {
    /// Its tension (the default: converged best from a cold start). The law's slope in the
    /// residual's Jacobian is taken at the current shape, so a command that would slacken a
    /// taut tendon at that shape linearises it as slack and the step drops its tension to zero,
    /// even where the rod, relaxing, keeps it taut.
    #[default]
    Tensions,
    /// Its tension before the law's clip, `y`, with `tau = clip(y, 0, max)` (rounded as the law
    /// is) and the residual `y - (pretension + gain (l - commanded))`: a step is linearised in the
    /// regime (taut, slack, at the limit) each tendon is in, and the clip is applied where the
    /// step lands, so a tension never goes negative. The plant's fallback when the tension
    /// unknowns fail (the same equilibrium; with [`TensionLaw::Fixed`] the same as `Tensions`).
    Unclipped,
}

/// Width \[N\] of the rounding of the tension law's corners (at 0 and at the largest tension).
pub const KINK_BAND: f64 = 1e-3;

/// The least `raw` that [`soft_clip`] maps to `tau` (0 and `max` are reached on whole rays:
/// their rays' inner ends).
fn soft_clip_inverse(tau: f64, max: f64) -> f64 {
    let b = KINK_BAND.min(0.25 * max);
    if tau <= 0.0 {
        -b
    } else if tau < b {
        2.0 * (b * tau).sqrt() - b
    } else if tau <= max - b {
        tau
    } else if tau < max {
        max + b - 2.0 * (b * (max - tau)).sqrt()
    } else {
        max + b
    }
}

/// `clip(raw, 0, max)` with its corners rounded quadratically over `[-b, b]` around 0 and
/// around `max`, and its slope d/d(raw).
fn soft_clip(raw: f64, max: f64) -> (f64, f64) {
    let b = KINK_BAND.min(0.25 * max);
    if raw <= -b {
        (0.0, 0.0)
    } else if raw < b {
        ((raw + b).powi(2) / (4.0 * b), (raw + b) / (2.0 * b))
    } else if raw <= max - b {
        (raw, 1.0)
    } else if raw < max + b {
        let e = max + b - raw;
        (max - e * e / (4.0 * b), e / (2.0 * b))
    } else {
        (max, 0.0)
    }
}

impl TensionLaw<'_> {
    /// What the law is driven by (commanded lengths, or the fixed tensions): the predictor
    /// scales the last change of the solution by the change of this.
    fn drive(&self) -> &[f64] {
        match self {
            TensionLaw::Fixed(t) => t,
            TensionLaw::Controller { commanded, .. } => commanded,
        }
    }

    /// Tension \[N\] of the unknown `y` of a tendon in `form`, and d tau / d y (the tensions
    /// themselves by default; measured: the unclipped tensions converged worse from a cold
    /// start, and solve the ticks where the tensions stall).
    fn tension(&self, y: f64, form: TendonUnknowns) -> (f64, f64) {
        match (self, form) {
            (TensionLaw::Controller { max, .. }, TendonUnknowns::Unclipped) => soft_clip(y, *max),
            _ => (y, 1.0),
        }
    }

    /// The unknown that stands for tension `tau` (the inverse of [`TensionLaw::tension`]).
    fn unknown(&self, tau: f64, form: TendonUnknowns) -> f64 {
        match (self, form) {
            (TensionLaw::Controller { max, .. }, TendonUnknowns::Unclipped) => soft_clip_inverse(tau, *max),
            _ => tau,
        }
    }

    /// What the unknown of tendon k must equal at path length `l` \[m\], and its slope \[N/m\].
    fn target(&self, k: usize, l: f64, form: TendonUnknowns) -> (f64, f64) {
        match self {
            TensionLaw::Fixed(t) => (t[k], 0.0),
            TensionLaw::Controller { commanded, gain, pretension, .. } if form == TendonUnknowns::Unclipped => (pretension + gain * (l - commanded[k]), *gain),
            TensionLaw::Controller { commanded, gain, pretension, max } => {
                let (t, s) = soft_clip(pretension + gain * (l - commanded[k]), *max);
                (t, s * gain)
            }
        }
    }
}

/// Counters of the solver's work.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SolveStats {
    /// LM steps tried.
    pub iterations: usize,
    /// Integrations of the rod (each a full RK4 pass from base to tip).
    pub integrations: usize,
    /// Finite-difference Jacobians taken.
    pub jacobians: usize,
}

/// A solved equilibrium.
#[derive(Debug, Clone)]
pub struct Equilibrium {
    /// The integration at the solution, with its nodes.
    pub integration: Integration,
    /// Tendon tensions (3N) \[N\].
    pub tensions: Vec<f64>,
    /// Largest residual \[N\].
    pub residual: f64,
    /// LM steps this solve took.
    pub iterations: usize,
}

/// The shooting solver and its warm start (the last solution and Jacobian).
#[derive(Debug, Clone)]
pub struct Shooting {
    x: DVector<f64>,
    /// The solution before the last one and the drives of the two (the predictor).
    x_prev: Option<DVector<f64>>,
    drive: Option<Vec<f64>>,
    drive_prev: Option<Vec<f64>>,
    jac: Option<DMatrix<f64>>,
    guess: Vector6<f64>,
    scale: f64,
    /// Convergence: largest residual \[N\].
    pub tol: f64,
    /// Most LM steps per solve.
    pub max_iterations: usize,
    /// Start from the secant predictor (else from the last solution).
    pub extrapolate: bool,
    pub stats: SolveStats,
}

impl Shooting {
    /// A cold start for `model`: the straight rod, its base carrying its weight, tendons at
    /// `tension` \[N\].
    pub fn new(model: &RodModel, tension: f64) -> Self {
        let nt = model.n_tendons();
        let scale = model.total_length();
        let mut x = DVector::zeros(6 + nt);
        let mut f = model.tip_force;
        let mut m = model.tip_moment + Vector3::new(0.0, 0.0, scale).cross(&model.tip_force);
        let mut z = 0.0;
        for i in 0..model.n_segments() {
            let w = model.weight(i) * model.length(i);
            f += w;
            m += Vector3::new(0.0, 0.0, z + 0.5 * model.length(i)).cross(&w);
            z += model.length(i);
        }
        for a in 0..3 {
            x[a] = f[a];
            x[3 + a] = m[a] / scale;
        }
        for k in 0..nt {
            x[6 + k] = tension;
        }
        let guess = Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0);
        Shooting {
            x,
            x_prev: None,
            drive: None,
            drive_prev: None,
            jac: None,
            guess,
            scale,
            tol: 1e-8,
            max_iterations: 60,
            extrapolate: true,
            stats: SolveStats::default(),
        }
    }

    /// The current unknowns (base force \[N\], base moment / length \[N\], tensions \[N\]).
    pub fn unknowns(&self) -> &[f64] {
        self.x.as_slice()
    }

    /// Forgets the Jacobian (the next solve takes one by differences) and the predictor.
    pub fn reset_jacobian(&mut self) {
        self.jac = None;
        self.x_prev = None;
        self.drive = None;
        self.drive_prev = None;
    }

    /// The physical point `(F(0), M(0)/l, tau)` of the unknowns `x`, and d tau / d y.
    fn physical(x: &DVector<f64>, law: &TensionLaw<'_>, form: TendonUnknowns) -> (DVector<f64>, Vec<f64>) {
        let mut p = x.clone();
        let mut d = vec![1.0; x.len() - 6];
        for k in 0..x.len() - 6 {
            (p[6 + k], d[k]) = law.tension(x[6 + k], form);
        }
        (p, d)
    }

    /// The unknowns in `form` of the physical point `p`.
    fn unknowns_of(p: &DVector<f64>, law: &TensionLaw<'_>, form: TendonUnknowns) -> DVector<f64> {
        let mut x = p.clone();
        for k in 0..p.len() - 6 {
            x[6 + k] = law.unknown(p[6 + k], form);
        }
        x
    }

    /// `G` at the physical point `x`.
    fn eval(&mut self, model: &RodModel, x: &DVector<f64>, nodes: bool) -> Result<(DVector<f64>, Integration)> {
        let nt = model.n_tendons();
        let f0 = Vector3::new(x[0], x[1], x[2]);
        let m0 = Vector3::new(x[3], x[4], x[5]) * self.scale;
        let tau: Vec<f64> = x.as_slice()[6..].to_vec();
        let integ = model.integrate(f0, m0, &tau, &self.guess, nodes)?;
        self.stats.integrations += 1;
        let mut g = DVector::zeros(6 + nt);
        let df = integ.tip.f - model.tip_force;
        let dm = (integ.tip.m - model.tip_moment) / self.scale;
        for a in 0..3 {
            g[a] = df[a];
            g[3 + a] = dm[a];
        }
        for k in 0..nt {
            g[6 + k] = (0..model.n_segments()).map(|s| integ.lengths[s * nt + k]).sum();
        }
        Ok((g, integ))
    }

    /// dG/dp at the physical point `x` by forward differences.
    fn fd_jacobian(&mut self, model: &RodModel, x: &DVector<f64>, g: &DVector<f64>) -> Result<DMatrix<f64>> {
        let n = x.len();
        let mut j = DMatrix::zeros(n, n);
        for c in 0..n {
            let h = 1e-6 * (1.0 + x[c].abs());
            let mut xc = x.clone();
            xc[c] += h;
            let (gc, _) = self.eval(model, &xc, false)?;
            j.set_column(c, &((gc - g) / h));
        }
        self.stats.jacobians += 1;
        Ok(j)
    }

    /// Residual at the unknowns `x` with `g = G(physical(x))`, and the targets' slopes.
    fn residual(x: &DVector<f64>, g: &DVector<f64>, law: &TensionLaw<'_>, form: TendonUnknowns) -> (DVector<f64>, Vec<f64>) {
        let n = x.len();
        let mut r = g.clone();
        let mut slope = vec![0.0; n - 6];
        for k in 0..n - 6 {
            let (t, s) = law.target(k, g[6 + k], form);
            r[6 + k] = x[6 + k] - t;
            slope[k] = s;
        }
        (r, slope)
    }

    /// Solves the equilibrium of `model` under `law`, from the last solution (the tensions as
    /// unknowns).
    pub fn solve(&mut self, model: &RodModel, law: TensionLaw<'_>) -> Result<Equilibrium> {
        self.solve_with(model, law, TendonUnknowns::Tensions)
    }

    /// As [`Shooting::solve`] with the tendons' unknowns `form`. The solver keeps the physical
    /// point (base wrench and tensions) between solves, so the forms can follow one another.
    pub fn solve_with(&mut self, model: &RodModel, law: TensionLaw<'_>, form: TendonUnknowns) -> Result<Equilibrium> {
        let n = 6 + model.n_tendons();
        if self.x.len() != n {
            return Err(Error::InvalidArgument { name: "plant".into(), expected: format!("a solver of {n} unknowns"), got: self.x.len().to_string() });
        }
        // Commands move smoothly from tick to tick: start from the last solution plus its last
        // change scaled by how much of the last command change is repeated now (first order in
        // the tick: 1 for a steady rate, 0 when the commands stop, -1 when they reverse).
        let now = law.drive().to_vec();
        let alpha = match (&self.drive, &self.drive_prev) {
            (Some(c1), Some(c0)) if self.extrapolate => {
                let last: f64 = c1.iter().zip(c0).map(|(a, b)| (a - b) * (a - b)).sum();
                let dot: f64 = now.iter().zip(c1).zip(c0).map(|((n, a), b)| (n - a) * (a - b)).sum();
                if last > 1e-30 {
                    (dot / last).clamp(-2.0, 2.0)
                } else {
                    0.0
                }
            }
            _ => 0.0,
        };
        let last = Self::unknowns_of(&self.x, &law, form);
        let mut x = match &self.x_prev {
            Some(p) if alpha != 0.0 => &last + (&last - Self::unknowns_of(p, &law, form)) * alpha,
            _ => last.clone(),
        };
        let (mut p, mut dtau) = Self::physical(&x, &law, form);
        let (mut g, mut integ) = match self.eval(model, &p, true) {
            Ok(v) => v,
            Err(_) => {
                x = last;
                (p, dtau) = Self::physical(&x, &law, form);
                self.eval(model, &p, true)?
            }
        };
        if self.jac.is_none() {
            self.jac = Some(self.fd_jacobian(model, &p, &g)?);
        }
        let (mut r, mut slope) = Self::residual(&x, &g, &law, form);
        let mut lambda = 0.0;
        let mut missed = 0;
        let mut iterations = 0;
        while r.amax() >= self.tol {
            if iterations >= self.max_iterations {
                return Err(Error::Numerical(format!(
                    "plant: the rod's shooting did not converge in {} steps (residual {:.3e} N)",
                    self.max_iterations,
                    r.amax()
                )));
            }
            iterations += 1;
            self.stats.iterations += 1;
            // Residual Jacobian: dG/dp dp/dx, and the tension rows e_k - slope_k dl_k/dx.
            let mut jr = self.jac.clone().expect("set above");
            for k in 0..n - 6 {
                let mut col = jr.column_mut(6 + k);
                col *= dtau[k];
            }
            for k in 0..n - 6 {
                let row = jr.row(6 + k) * (-slope[k]);
                jr.set_row(6 + k, &row);
                jr[(6 + k, 6 + k)] += 1.0;
            }
            let step = if lambda == 0.0 {
                jr.clone().lu().solve(&(-&r))
            } else {
                let jt = jr.transpose();
                let mut a = &jt * &jr;
                for d in 0..n {
                    a[(d, d)] *= 1.0 + lambda;
                    a[(d, d)] += 1e-15;
                }
                a.lu().solve(&(-(&jt * &r)))
            };
            let xn = match step.filter(|d| d.iter().all(|v| v.is_finite())) {
                Some(dx) => &x + dx,
                None => {
                    lambda = if lambda == 0.0 { 1e-3 } else { lambda * 10.0 };
                    self.jac = Some(self.fd_jacobian(model, &p, &g)?);
                    continue;
                }
            };
            let (pn, dn) = Self::physical(&xn, &law, form);
            let Ok((gn, integ_n)) = self.eval(model, &pn, true) else {
                lambda = if lambda == 0.0 { 1e-3 } else { lambda * 10.0 };
                missed += 1;
                if missed >= 2 {
                    self.jac = Some(self.fd_jacobian(model, &p, &g)?);
                    missed = 0;
                }
                continue;
            };
            // Broyden: the Jacobian of G learns from every step taken, accepted or not.
            let dp = &pn - &p;
            let dd = dp.norm_squared();
            if dd > 0.0 {
                let jac = self.jac.as_mut().expect("set above");
                let corr = (&gn - &g - &*jac * &dp) / dd;
                *jac += &corr * dp.transpose();
            }
            let (rn, sn) = Self::residual(&xn, &gn, &law, form);
            if rn.norm() < r.norm() {
                // Progress slower than halving the residual means the Broyden Jacobian has gone
                // stale: count it as a miss.
                missed = if rn.norm() > 0.5 * r.norm() { missed + 1 } else { 0 };
                if missed >= 2 {
                    self.jac = Some(self.fd_jacobian(model, &pn, &gn)?);
                    missed = 0;
                }
                (x, p, dtau, g, integ, r, slope) = (xn, pn, dn, gn, integ_n, rn, sn);
                lambda = if lambda < 1e-9 { 0.0 } else { lambda * 0.1 };
            } else {
                lambda = if lambda == 0.0 { 1e-3 } else { lambda * 10.0 };
                missed += 1;
                if missed >= 2 {
                    self.jac = Some(self.fd_jacobian(model, &p, &g)?);
                    missed = 0;
                }
            }
        }
        // A slow solve means a stale Jacobian: take a fresh one at the solution for the next.
        if iterations > 3 {
            self.jac = Some(self.fd_jacobian(model, &p, &g)?);
        }
        // The base strains of the solution start the next solve's integrations.
        self.guess = integ.base_strains;
        let tau: Vec<f64> = p.as_slice()[6..].to_vec();
        // The physical point (with the tensions as unknowns, the same as x).
        self.x_prev = Some(std::mem::replace(&mut self.x, p));
        self.drive_prev = self.drive.replace(now);
        Ok(Equilibrium { integration: integ, tensions: tau, residual: r.amax(), iterations })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unclipped_unknown_of_a_tension_maps_back_to_it_in_every_part_of_the_clip() {
        let max = 50.0;
        for tau in [0.0, 1e-5, 0.5 * KINK_BAND, 0.999 * KINK_BAND, KINK_BAND, 0.3, 10.0, max - KINK_BAND, max - 1e-5, max] {
            let y = soft_clip_inverse(tau, max);
            let (back, _) = soft_clip(y, max);
            assert!((back - tau).abs() < 1e-12, "tau {tau}: y {y}, back {back}");
        }
        // Slack and saturated: the inner ends of the flat rays, where the slope is zero.
        assert_eq!(soft_clip(soft_clip_inverse(-1.0, max), max), (0.0, 0.0));
        assert_eq!(soft_clip(soft_clip_inverse(60.0, max), max), (max, 0.0));
    }
}
