//! The safety filter as one small quadratic program per tick:
//!
//! ```text
//! min_u,s  |u - u_nom|^2 + rho * sum(s)
//! s.t.     a_i . u <= b_i + s_i,  s_i >= 0      (one barrier row per guarded pair)
//!          lo <= u <= hi                         (tendon rate and length box)
//! ```
//!
//! The hard program (no slacks) is solved first, by default with the exact dual active-set
//! method of [`active_set`] (Goldfarb-Idnani; a few working-set steps over the rows and the box,
//! about 1 us for the 3-sphere bench rows). Its answer is returned only when it passes a KKT
//! check; when it cannot certify one (step cap, degenerate working set) Clarabel (pure Rust,
//! interior point) solves the hard program instead. When the barriers cannot hold together (the
//! active set's Farkas certificate, or Clarabel's verdict), the program with slacks is solved by
//! Clarabel: it is feasible for every input (u = 0 is in the box), and with the exact (L1)
//! penalty `rho` the command is the least-violating one; the outcome says so. [`Solver::Clarabel`]
//! keeps the Clarabel-only path for comparison ([`filter_with`]). Both run from scratch each
//! tick: the active set starts at `u_nom` (the program is small, 3N variables and rows + 6N
//! constraints, and its working set rarely holds more than a few), Clarabel from its own central
//! point.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

use super::active_set::{self, Projection};
use super::safety::Barrier;

/// Exact-penalty weight of the slacks (in the scaled variables, whose multipliers are O(1)).
const RHO: f64 = 1e3;
/// A slack above this (scaled) counts as an infeasible barrier set.
const SLACK_TOL: f64 = 1e-7;

/// What the filter did in one tick.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct QpOutcome {
    /// The command changed (a barrier or the box was active).
    pub filtered: bool,
    /// The barriers could not all hold: the command is the least-violating one.
    pub infeasible: bool,
    /// The solver failed (numerical trouble): the command is the stop command (zero rates).
    pub failed: bool,
    /// Number of barrier rows in the program.
    pub rows: usize,
    /// Largest barrier violation of the returned command \[m/s\] (0 when feasible).
    pub violation: f64,
}

/// Which solver answers the hard program.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Solver {
    /// Clarabel for the hard program too (the comparison).
    Clarabel,
    /// The exact active-set method ([`active_set`]); Clarabel only when it cannot certify an answer,
    /// and for the slack program.
    #[default]
    ActiveSet,
}

/// Filters `u` (3N, the nominal command on entry, the safe command on return) through `rows` and
/// the box `bx` of admissible rates, with the default [`Solver`].
pub fn filter(u: &mut [f64], rows: &[Barrier], bx: &[(f64, f64)]) -> QpOutcome {
    filter_with(u, rows, bx, Solver::default())
}

/// [`filter`] with the hard program solved by `solver`.
pub fn filter_with(u: &mut [f64], rows: &[Barrier], bx: &[(f64, f64)], solver: Solver) -> QpOutcome {
    let n = u.len();
    let m = rows.len();
    let nominal = u.to_vec();
    let inside_box = nominal.iter().zip(bx).all(|(v, (lo, hi))| v >= lo && v <= hi);
    let holds = |u: &[f64]| rows.iter().all(|r| dot(&r.a, u) <= r.bound);
    if inside_box && holds(&nominal) {
        return QpOutcome { rows: m, ..Default::default() };
    }
    // The hard program first (the common case): the active-set answer is exact and certified;
    // a certified infeasibility goes straight to the slack program, anything uncertain to Clarabel.
    let mut hard_infeasible = false;
    if solver == Solver::ActiveSet {
        match active_set::project(&nominal, rows, bx) {
            Projection::Solved(s) => {
                u.copy_from_slice(&s.u);
                let violation = rows.iter().map(|r| (dot(&r.a, u) - r.bound).max(0.0)).fold(0.0, f64::max);
                return QpOutcome { filtered: true, infeasible: false, failed: false, rows: m, violation };
            }
            Projection::Infeasible => hard_infeasible = true,
            Projection::Unknown => {}
        }
    }
    // Scale rates by the largest box extent so that the variables are O(1) for the solver.
    let scale = bx.iter().map(|(lo, hi)| lo.abs().max(hi.abs())).fold(0.0, f64::max).max(1e-12);
    // The slack program only when the hard one is infeasible.
    let hard = if hard_infeasible { None } else { solve(&nominal, rows, bx, scale, false, Accuracy::Default) };
    let x = match hard {
        Some(x) => x,
        None => match solve(&nominal, rows, bx, scale, true, Accuracy::Default) {
            Some(x) => x,
            None => return stop(u, bx, m),
        },
    };
    for ((o, v), (lo, hi)) in u.iter_mut().zip(&x[..n]).zip(bx) {
        *o = (v * scale).clamp(*lo, *hi);
    }
    let slack = x[n..].iter().copied().fold(0.0, f64::max);
    let violation = rows.iter().map(|r| (dot(&r.a, u) - r.bound).max(0.0)).fold(0.0, f64::max);
    QpOutcome { filtered: true, infeasible: slack > SLACK_TOL, failed: false, rows: m, violation }
}

/// Clarabel's stopping tolerances: its defaults (1e-8 on the scaled residuals and gap, the
/// filter's), or tight ones (1e-12, for reference answers in tests).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Accuracy {
    Default,
    Tight,
}

/// The hard program's answer from Clarabel at tight tolerances (1e-12 on the scaled residuals,
/// up to 200 iterations), for comparing solvers: the filter's Clarabel path stops at 1e-8, where
/// an ill-conditioned vertex leaves its command up to about 1e-4 of the box scale off the optimum
/// (and, along a flat direction of the objective, more: 2.65e-3 on one program of a CI run's
/// random 2000, its objective 1.3e-8 above the active set's certified answer; tests/qp_solvers.rs).
/// `None` when Clarabel does not solve it (infeasible included).
pub fn clarabel_reference(nominal: &[f64], rows: &[Barrier], bx: &[(f64, f64)]) -> Option<Vec<f64>> {
    let scale = bx.iter().map(|(lo, hi)| lo.abs().max(hi.abs())).fold(0.0, f64::max).max(1e-12);
    let x = solve(nominal, rows, bx, scale, false, Accuracy::Tight)?;
    Some(x.iter().zip(bx).map(|(v, (lo, hi))| (v * scale).clamp(*lo, *hi)).collect())
}

/// Solves the scaled program (`v = u / scale`); with `slacks`, the exact-penalty form that is
/// feasible for every input. `None` when the solver reports anything but a solution.
fn solve(nominal: &[f64], rows: &[Barrier], bx: &[(f64, f64)], scale: f64, slacks: bool, accuracy: Accuracy) -> Option<Vec<f64>> {
    let n = nominal.len();
    let m = rows.len();
    let ns = if slacks { m } else { 0 };
    let nv = n + ns;
    // P = diag(2 for u, 0 for s) (upper triangle), q = (-2 u_nom / scale, rho).
    let p = CscMatrix::new(nv, nv, (0..=nv).map(|k| k.min(n)).collect(), (0..n).collect(), vec![2.0; n]);
    let mut q: Vec<f64> = nominal.iter().map(|v| -2.0 * v / scale).collect();
    q.extend(std::iter::repeat_n(RHO, ns));
    // Rows: m barriers (normalised), the slack signs, n upper and n lower box bounds.
    let nr = m + ns + 2 * n;
    let mut dense = vec![0.0; nr * nv];
    let mut b = vec![0.0; nr];
    for (i, r) in rows.iter().enumerate() {
        let norm = r.aa.sqrt().max(1e-300);
        for k in 0..n {
            dense[i * nv + k] = r.a[k] * scale / norm;
        }
        b[i] = r.bound / norm;
        if slacks {
            dense[i * nv + n + i] = -1.0;
            dense[(m + i) * nv + n + i] = -1.0;
        }
    }
    for (k, (lo, hi)) in bx.iter().enumerate() {
        dense[(m + ns + k) * nv + k] = 1.0;
        b[m + ns + k] = hi / scale;
        dense[(m + ns + n + k) * nv + k] = -1.0;
        b[m + ns + n + k] = -lo / scale;
    }
    let a = csc(&dense, nr, nv);
    let cones = [NonnegativeConeT(nr)];
    let mut settings = DefaultSettingsBuilder::default().verbose(false).max_iter(60).equilibrate_enable(false).build().ok()?;
    if accuracy == Accuracy::Tight {
        (settings.tol_gap_abs, settings.tol_gap_rel, settings.tol_feas, settings.max_iter) = (1e-12, 1e-12, 1e-12, 200);
    }
    // Clarabel 0.10 checks the problem's dimensions with assertions; the data above is consistent
    // by construction, and a panic would still be caught here rather than cross the FFI.
    let solved = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings);
        solver.solve();
        (solver.solution.status, solver.solution.x)
    }));
    match solved {
        Ok((SolverStatus::Solved, x)) if x.iter().all(|v| v.is_finite()) => Some(x),
        Ok((SolverStatus::AlmostSolved, x)) if accuracy == Accuracy::Default && x.iter().all(|v| v.is_finite()) => Some(x),
        _ => None,
    }
}

/// The defined fallback when the solver cannot answer: stop (zero rates, inside the box).
fn stop(u: &mut [f64], bx: &[(f64, f64)], m: usize) -> QpOutcome {
    for (o, (lo, hi)) in u.iter_mut().zip(bx) {
        *o = 0.0f64.clamp(*lo, *hi);
    }
    QpOutcome { filtered: true, infeasible: false, failed: true, rows: m, violation: 0.0 }
}

fn dot(a: &[f64], u: &[f64]) -> f64 {
    a.iter().zip(u).map(|(a, u)| a * u).sum()
}

/// A dense row-major matrix (rows x cols) in compressed sparse columns, zeros dropped.
fn csc(dense: &[f64], rows: usize, cols: usize) -> CscMatrix<f64> {
    let mut colptr = Vec::with_capacity(cols + 1);
    let mut rowval = Vec::new();
    let mut nzval = Vec::new();
    colptr.push(0);
    for c in 0..cols {
        for r in 0..rows {
            let v = dense[r * cols + c];
            if v != 0.0 {
                rowval.push(r);
                nzval.push(v);
            }
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(rows, cols, colptr, rowval, nzval)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(a: Vec<f64>, bound: f64) -> Barrier {
        let aa = a.iter().map(|v| v * v).sum();
        Barrier { a, bound, aa }
    }

    #[test]
    fn projects_onto_one_half_space_in_closed_form() {
        // min |u - (1, 0)|^2 s.t. u_x <= 0.25 inside a wide box: u = (0.25, 0).
        let mut u = vec![1.0, 0.0];
        let out = filter(&mut u, &[row(vec![1.0, 0.0], 0.25)], &[(-2.0, 2.0), (-2.0, 2.0)]);
        assert!(out.filtered && !out.infeasible && !out.failed);
        assert!((u[0] - 0.25).abs() < 1e-6 && u[1].abs() < 1e-6, "{u:?}");
    }

    #[test]
    fn a_command_that_already_holds_is_untouched() {
        let mut u = vec![0.1, -0.2];
        let out = filter(&mut u, &[row(vec![1.0, 1.0], 1.0)], &[(-1.0, 1.0), (-1.0, 1.0)]);
        assert_eq!(u, vec![0.1, -0.2]);
        assert!(!out.filtered);
    }

    #[test]
    fn contradicting_barriers_give_the_least_violating_command_and_say_so() {
        // u_x <= -1 and -u_x <= -1 (u_x >= 1) cannot both hold.
        let mut u = vec![0.3];
        let out = filter(&mut u, &[row(vec![1.0], -1.0), row(vec![-1.0], -1.0)], &[(-2.0, 2.0)]);
        assert!(out.infeasible && !out.failed);
        assert!(u[0].abs() <= 1.0 + 1e-6);
    }
}
