//! An exact dense solver for the safety filter's projection (`navigation/qp.rs`):
//!
//! ```text
//! min_u  |u - u_nom|^2
//! s.t.   a_i . u <= b_i      (barrier rows, typically 0-12)
//!        lo <= u <= hi        (the rate box, 3N variables)
//! ```
//!
//! The dual active-set method of Goldfarb and Idnani (1983) with the Hessian 2I: it starts at the
//! unconstrained minimum `u_nom` (the box and the rows all treated as constraints), adds the most
//! violated constraint, and walks along the projection of its normal onto the null space of the
//! working set, dropping a working constraint whose multiplier would turn negative. Every step
//! keeps the multipliers non-negative and the working set at equality, so the first point that
//! violates nothing is the projection. The normals of the working set are kept as a thin QR
//! factorisation (a column appended on add, refactored on drop); with one or two active
//! constraints the step is the closed-form projection onto their intersection.
//!
//! The variables are scaled as in Clarabel's program (`v = u / scale`, `scale` the largest box
//! extent) and the normals are unit vectors in v, so every tolerance below is absolute in O(1)
//! units. The answer is
//! certified before it is returned: primal feasible, complementary, multipliers non-negative,
//! stationary. When it cannot be certified (step cap, a degenerate working set, non-finite input)
//! the answer is [`Projection::Unknown`] and the caller falls back to Clarabel. An infeasible hard
//! program is reported only with a checked Farkas certificate (a non-negative combination of the
//! constraints that no point of the box satisfies). Allocation: a few vectors of 3N or
//! (rows + 6N) entries per call, none inside the loop.

use super::safety::Barrier;

/// A violation above this (scaled units) puts a constraint into the working set.
const ADD_TOL: f64 = 1e-12;
/// A step direction shorter than this (unit normals) means the normal depends on the working set.
const DEP_TOL: f64 = 1e-10;
/// Certified answer: constraint residuals and stationarity within these (scaled units).
const FEAS_TOL: f64 = 1e-10;
const STAT_TOL: f64 = 1e-9;
/// Slack of the Farkas certificate beyond its own rounding (scaled units).
const CERT_TOL: f64 = 1e-9;

/// The projection with its multipliers, for the objective `|u - u_nom|^2` in the caller's units:
/// `2 (u - u_nom) + sum_i rows_i a_i + upper - lower = 0` (componentwise for the box).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// The safe command (3N) \[m/s\], inside the box.
    pub u: Vec<f64>,
    /// Multipliers of the barrier rows (one per row), >= 0.
    pub rows: Vec<f64>,
    /// Multipliers of `u <= hi` and of `u >= lo` (3N each), >= 0.
    pub upper: Vec<f64>,
    pub lower: Vec<f64>,
    /// Working-set steps taken (adds, drops and partial steps).
    pub steps: usize,
}

/// What the active-set method concluded.
#[derive(Debug, Clone, PartialEq)]
pub enum Projection {
    /// The certified projection.
    Solved(Solution),
    /// The rows and the box cannot all hold (Farkas certificate checked).
    Infeasible,
    /// No certified answer (step cap, degenerate working set, non-finite data): ask another solver.
    Unknown,
}

/// The scaled program: rows `0..m` are the barriers, `m..m+n` the upper and `m+n..m+2n` the lower
/// box bounds (normals `+e_k` and `-e_k`).
struct Program {
    n: usize,
    m: usize,
    /// Unit barrier normals (m x n, row-major).
    a: Vec<f64>,
    /// Right-hand sides of all m + 2n constraints.
    b: Vec<f64>,
}

impl Program {
    fn count(&self) -> usize {
        self.m + 2 * self.n
    }

    /// `normal_j . x`
    fn dot(&self, j: usize, x: &[f64]) -> f64 {
        let (n, m) = (self.n, self.m);
        if j < m {
            dot(&self.a[j * n..(j + 1) * n], x)
        } else if j < m + n {
            x[j - m]
        } else {
            -x[j - m - n]
        }
    }

    /// `y += alpha * normal_j`
    fn axpy(&self, j: usize, alpha: f64, y: &mut [f64]) {
        let (n, m) = (self.n, self.m);
        if j < m {
            y.iter_mut().zip(&self.a[j * n..(j + 1) * n]).for_each(|(y, a)| *y += alpha * a);
        } else if j < m + n {
            y[j - m] += alpha;
        } else {
            y[j - m - n] -= alpha;
        }
    }

    fn normal(&self, j: usize, out: &mut [f64]) {
        out.iter_mut().for_each(|v| *v = 0.0);
        self.axpy(j, 1.0, out);
    }

    /// Violation of constraint j at x (> 0 violated).
    fn violation(&self, j: usize, x: &[f64]) -> f64 {
        self.dot(j, x) - self.b[j]
    }
}

/// The working set: constraint indices, their multipliers, and the thin QR factorisation of their
/// normals (Q n x q column-major, R q x q upper triangular, column j at `r[j * n..]`).
struct Working {
    act: Vec<usize>,
    lam: Vec<f64>,
    q: Vec<f64>,
    r: Vec<f64>,
}

impl Working {
    /// Refactors the normals of `act` from scratch (after a drop). False when they are
    /// (numerically) dependent.
    fn refactor(&mut self, p: &Program, col: &mut [f64]) -> bool {
        let n = p.n;
        self.r.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..self.act.len() {
            p.normal(self.act[i], col);
            // Gram-Schmidt twice is enough for orthogonality to rounding.
            for _ in 0..2 {
                for l in 0..i {
                    let c = dot(&self.q[l * n..(l + 1) * n], col);
                    self.r[i * n + l] += c;
                    col.iter_mut().zip(&self.q[l * n..(l + 1) * n]).for_each(|(v, q)| *v -= c * q);
                }
            }
            let norm = dot(col, col).sqrt();
            if !(norm > DEP_TOL) {
                return false;
            }
            self.r[i * n + i] = norm;
            self.q[i * n..(i + 1) * n].iter_mut().zip(col.iter()).for_each(|(q, v)| *q = v / norm);
        }
        true
    }

    /// For the normal `ap`: `w = Q^T ap`, `z = ap - Q w` (its part outside the working span) and
    /// `rv = R^-1 w` (`ap = N rv + z`).
    fn split(&self, n: usize, ap: &[f64], z: &mut [f64], w: &mut [f64], rv: &mut [f64]) {
        let k = self.act.len();
        z.copy_from_slice(ap);
        w[..k].iter_mut().for_each(|v| *v = 0.0);
        for _ in 0..2 {
            for l in 0..k {
                let c = dot(&self.q[l * n..(l + 1) * n], z);
                w[l] += c;
                z.iter_mut().zip(&self.q[l * n..(l + 1) * n]).for_each(|(v, q)| *v -= c * q);
            }
        }
        for i in (0..k).rev() {
            let mut s = w[i];
            for j in i + 1..k {
                s -= self.r[j * n + i] * rv[j];
            }
            rv[i] = s / self.r[i * n + i];
        }
    }

    /// Appends constraint `j` with multiplier `lam`, given its split `(z, w)` against the set.
    fn add(&mut self, n: usize, j: usize, lam: f64, z: &[f64], w: &[f64]) {
        let k = self.act.len();
        let norm = dot(z, z).sqrt();
        self.q[k * n..(k + 1) * n].iter_mut().zip(z).for_each(|(q, v)| *q = v / norm);
        self.r[k * n..k * n + k].copy_from_slice(&w[..k]);
        self.r[k * n + k] = norm;
        self.act.push(j);
        self.lam.push(lam);
    }
}

/// Projects `nominal` (3N) \[m/s\] onto the rows and the box `bx` (3N pairs, `lo <= hi`).
pub fn project(nominal: &[f64], rows: &[Barrier], bx: &[(f64, f64)]) -> Projection {
    let n = nominal.len();
    let m = rows.len();
    let finite = nominal.iter().all(|v| v.is_finite())
        && bx.iter().all(|(lo, hi)| lo.is_finite() && hi.is_finite() && lo <= hi)
        && rows.iter().all(|r| r.a.len() == n && r.bound.is_finite() && r.a.iter().all(|v| v.is_finite()));
    if bx.len() != n || !finite {
        return Projection::Unknown;
    }
    // Clarabel's scaling (qp.rs), v = u / scale, with unit normals in v.
    let scale = bx.iter().map(|(lo, hi)| lo.abs().max(hi.abs())).fold(0.0, f64::max).max(1e-12);
    let mut a = vec![0.0; m * n];
    let mut b = Vec::with_capacity(m + 2 * n);
    let mut norms = Vec::with_capacity(m);
    for (i, r) in rows.iter().enumerate() {
        let norm = dot(&r.a, &r.a).sqrt().max(1e-300);
        a[i * n..(i + 1) * n].iter_mut().zip(&r.a).for_each(|(o, v)| *o = v / norm);
        b.push(r.bound / (norm * scale));
        norms.push(norm);
    }
    b.extend(bx.iter().map(|(_, hi)| hi / scale));
    b.extend(bx.iter().map(|(lo, _)| -lo / scale));
    let p = Program { n, m, a, b };
    let v0: Vec<f64> = nominal.iter().map(|u| u / scale).collect();

    let mut v = v0.clone();
    let mut ws = Working { act: Vec::with_capacity(n), lam: Vec::with_capacity(n), q: vec![0.0; n * n], r: vec![0.0; n * n] };
    let (mut ap, mut z, mut w, mut rv, mut col) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut steps = 0;
    // Each add raises the dual objective, so the method ends in finitely many steps; the cap
    // only guards against cycling on degenerate (zero-length) steps.
    let cap = 4 * p.count() + 16;
    loop {
        let mut worst = (usize::MAX, ADD_TOL);
        for j in 0..p.count() {
            if !ws.act.contains(&j) {
                let viol = p.violation(j, &v);
                if viol > worst.1 {
                    worst = (j, viol);
                }
            }
        }
        let jp = worst.0;
        if jp == usize::MAX {
            break;
        }
        p.normal(jp, &mut ap);
        let mut lam_p = 0.0;
        loop {
            steps += 1;
            if steps > cap {
                return Projection::Unknown;
            }
            ws.split(n, &ap, &mut z, &mut w, &mut rv);
            let k = ws.act.len();
            // Partial (dual) step: the first working multiplier to reach zero.
            let mut t1 = f64::INFINITY;
            let mut drop = usize::MAX;
            for i in 0..k {
                if rv[i] > 0.0 {
                    let t = ws.lam[i] / rv[i];
                    if t < t1 {
                        t1 = t;
                        drop = i;
                    }
                }
            }
            // Full (primal) step: constraint jp becomes active.
            let zz = dot(&z, &z);
            // (n working constraints span everything: no room for another, whatever rounding says.)
            let t2 = if k < n && zz.sqrt() > DEP_TOL { p.violation(jp, &v) / zz } else { f64::INFINITY };
            if t1.is_infinite() && t2.is_infinite() {
                return if farkas(&p, &ws.act, &rv[..k], jp) { Projection::Infeasible } else { Projection::Unknown };
            }
            let t = t1.min(t2);
            if t2.is_finite() {
                v.iter_mut().zip(&z).for_each(|(v, z)| *v -= t * z);
            }
            ws.lam.iter_mut().zip(&rv[..k]).for_each(|(l, r)| *l = (*l - t * r).max(0.0));
            lam_p += t;
            if t2 <= t1 {
                ws.add(n, jp, lam_p, &z, &w);
                break;
            }
            ws.act.remove(drop);
            ws.lam.remove(drop);
            if !ws.refactor(&p, &mut col) {
                return Projection::Unknown;
            }
        }
    }
    certify(&p, &ws, &v0, &v, scale, &norms, bx, steps)
}

/// Checks the infeasibility certificate `y = (1 for jp, -rv for the working set) >= 0`:
/// `sum y_j (normal_j . v - b_j) <= 0` for every feasible v, while `e = sum y_j normal_j` is
/// (nearly) zero and `sum y_j b_j < -|e|_1`, impossible for any v in the box (|v_k| <= 1).
fn farkas(p: &Program, act: &[usize], rv: &[f64], jp: usize) -> bool {
    let mut e = vec![0.0; p.n];
    p.axpy(jp, 1.0, &mut e);
    let mut yb = p.b[jp];
    let mut y1 = 1.0;
    for (&j, &r) in act.iter().zip(rv) {
        p.axpy(j, -r, &mut e);
        yb -= r * p.b[j];
        y1 += r.abs();
    }
    let e1: f64 = e.iter().map(|v| v.abs()).sum();
    yb < -(e1 + CERT_TOL * y1)
}

/// The KKT check of the final point, and the answer in the caller's units.
#[allow(clippy::too_many_arguments)]
fn certify(p: &Program, ws: &Working, v0: &[f64], v: &[f64], scale: f64, norms: &[f64], bx: &[(f64, f64)], steps: usize) -> Projection {
    let (n, m) = (p.n, p.m);
    if !v.iter().all(|x| x.is_finite()) || !ws.lam.iter().all(|l| l.is_finite() && *l >= 0.0) {
        return Projection::Unknown;
    }
    if !(0..p.count()).all(|j| p.violation(j, v) <= FEAS_TOL) || !ws.act.iter().all(|&j| p.violation(j, v).abs() <= FEAS_TOL) {
        return Projection::Unknown;
    }
    let mut g: Vec<f64> = v.iter().zip(v0).map(|(v, v0)| v - v0).collect();
    for (&j, &l) in ws.act.iter().zip(&ws.lam) {
        p.axpy(j, l, &mut g);
    }
    let size = 1.0 + v0.iter().fold(0.0f64, |s, x| s.max(x.abs()));
    if !(g.iter().fold(0.0f64, |s, x| s.max(x.abs())) <= STAT_TOL * size) {
        return Projection::Unknown;
    }
    // Multipliers of 0.5 |v - v0|^2 on the scaled, normalised constraints, to |u - u_nom|^2 on
    // the caller's: a row's by 2 scale / |a|, a bound's by 2 scale.
    let mut sol = Solution { u: vec![0.0; n], rows: vec![0.0; m], upper: vec![0.0; n], lower: vec![0.0; n], steps };
    for (o, (x, (lo, hi))) in sol.u.iter_mut().zip(v.iter().zip(bx)) {
        *o = (x * scale).clamp(*lo, *hi);
    }
    for (&j, &l) in ws.act.iter().zip(&ws.lam) {
        if j < m {
            sol.rows[j] = 2.0 * scale * l / norms[j];
        } else if j < m + n {
            sol.upper[j - m] = 2.0 * scale * l;
        } else {
            sol.lower[j - m - n] = 2.0 * scale * l;
        }
    }
    Projection::Solved(sol)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(a: Vec<f64>, bound: f64) -> Barrier {
        let aa = a.iter().map(|v| v * v).sum();
        Barrier { a, bound, aa }
    }

    fn solved(p: Projection) -> Solution {
        match p {
            Projection::Solved(s) => s,
            other => panic!("expected a solution, got {other:?}"),
        }
    }

    #[test]
    fn one_row_is_the_closed_form_projection() {
        // u_x + u_y <= 0 from (1, 1): (0, 0), multiplier 2 (2 (u - u0) + lam a = 0).
        let s = solved(project(&[1.0, 1.0], &[row(vec![1.0, 1.0], 0.0)], &[(-2.0, 2.0), (-2.0, 2.0)]));
        assert!(s.u.iter().all(|v| v.abs() < 1e-12), "{s:?}");
        assert!((s.rows[0] - 2.0).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn the_box_alone_clamps() {
        let s = solved(project(&[3.0, -0.5, -4.0], &[], &[(-1.0, 1.0), (-1.0, 1.0), (-1.0, 1.0)]));
        assert_eq!(s.u, vec![1.0, -0.5, -1.0]);
        assert_eq!(s.upper, vec![4.0, 0.0, 0.0]);
        assert_eq!(s.lower, vec![0.0, 0.0, 6.0]);
    }

    #[test]
    fn a_row_that_meets_the_box_drops_nothing_it_needs() {
        // u_x <= 0.5 with u_y <= 1 (box), from (2, 2): (0.5, 1).
        let s = solved(project(&[2.0, 2.0], &[row(vec![1.0, 0.0], 0.5)], &[(-1.0, 1.0), (-1.0, 1.0)]));
        assert!((s.u[0] - 0.5).abs() < 1e-12 && (s.u[1] - 1.0).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn contradicting_rows_are_infeasible_and_a_tie_is_not() {
        let bx = [(-2.0, 2.0)];
        assert_eq!(project(&[0.3], &[row(vec![1.0], -1.0), row(vec![-1.0], -1.0)], &bx), Projection::Infeasible);
        // A row beyond the box.
        assert_eq!(project(&[0.3], &[row(vec![1.0], -3.0)], &bx), Projection::Infeasible);
        // u <= -1 and u >= -1: the single point -1.
        let s = solved(project(&[0.3], &[row(vec![1.0], -1.0), row(vec![-1.0], 1.0)], &bx));
        assert!((s.u[0] + 1.0).abs() < 1e-12, "{s:?}");
    }

    #[test]
    fn non_finite_input_is_unknown_not_nan() {
        assert_eq!(project(&[f64::NAN], &[], &[(-1.0, 1.0)]), Projection::Unknown);
        assert_eq!(project(&[0.0], &[row(vec![f64::INFINITY], 0.0)], &[(-1.0, 1.0)]), Projection::Unknown);
    }
}
