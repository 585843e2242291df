//! From task-space velocities to tendon rates: damped pseudo-inverses (eq. 11.14) and limits.

use nalgebra::{Matrix3, SymmetricEigen, Vector3};

use crate::kinematics::Robot;

/// Below this smallest singular value of J the pseudo-inverse is damped.
pub const DAMPING_ONSET: f64 = 0.05;

/// `J^+ v` with `J^+ = J^T (J J^T + lambda^2 I)^-1`, J row-major 3 x n, written into `out` (n).
/// lambda rises smoothly from 0 (sigma_min >= [`DAMPING_ONSET`]) to `damping` (sigma_min = 0), so
/// away from singularities this is exactly the chapter's `J^T (J J^T)^-1`.
pub fn damped_pinv_apply(jac: &[f64], n: usize, v: &Vector3<f64>, damping: f64, out: &mut [f64]) {
    let mut jjt = Matrix3::zeros();
    for r in 0..3 {
        for c in r..3 {
            let s: f64 = (0..n).map(|k| jac[r * n + k] * jac[c * n + k]).sum();
            jjt[(r, c)] = s;
            jjt[(c, r)] = s;
        }
    }
    let smin2 = SymmetricEigen::new(jjt).eigenvalues.min().max(0.0);
    let onset2 = DAMPING_ONSET * DAMPING_ONSET;
    let lambda2 = if smin2 < onset2 { (1.0 - smin2 / onset2) * damping * damping } else { 0.0 };
    // With no damping at an exact singularity, fall back to a tiny ridge rather than divide by 0.
    let a = jjt + Matrix3::identity() * lambda2.max(1e-14 * jjt.trace().max(1e-300));
    let w = match a.cholesky() {
        Some(ch) => ch.solve(v),
        None => Vector3::zeros(),
    };
    for k in 0..n {
        out[k] = jac[k] * w[0] + jac[n + k] * w[1] + jac[2 * n + k] * w[2];
    }
}

/// Per-tendon interval of admissible rates for state `q` over one tick `dt`: within the rate
/// limit, and keeping `q + dt*u` within the deviation limits (a state already outside its limits
/// may still move back inside). Always contains 0.
pub fn rate_box(robot: &Robot, q: &[f64], dt: f64) -> Vec<(f64, f64)> {
    rate_box_within(robot, q, dt, 0.0)
}

/// [`rate_box`] with the deviation limits pulled in by `band` \[m\]: for commands planned on an
/// estimate, so that a tendon the estimate puts just short of its limit (and the true robot at
/// it) is not counted on to move further.
pub fn rate_box_within(robot: &Robot, q: &[f64], dt: f64, band: f64) -> Vec<(f64, f64)> {
    box_within(robot, q, dt, band, true)
}

/// [`rate_box_within`] without the rate limits: the rates that keep `q + dt*u` within the
/// deviation limits pulled in by `band` \[m\] (always containing 0). For a command whose rates a
/// uniform scaling brings within the rate limits afterwards, keeping its direction.
pub fn deviation_box_within(robot: &Robot, q: &[f64], dt: f64, band: f64) -> Vec<(f64, f64)> {
    box_within(robot, q, dt, band, false)
}

fn box_within(robot: &Robot, q: &[f64], dt: f64, band: f64, rates: bool) -> Vec<(f64, f64)> {
    let mut b = Vec::with_capacity(robot.n_tendons());
    for (i, seg) in robot.segments().iter().enumerate() {
        let rate_max = if rates { seg.rate_max } else { f64::INFINITY };
        for j in 3 * i..3 * i + 3 {
            let lo = ((seg.tendon_min + band - q[j]) / dt).max(-rate_max).min(0.0);
            let hi = ((seg.tendon_max - band - q[j]) / dt).min(rate_max).max(0.0);
            b.push((lo, hi));
        }
    }
    b
}

/// The velocity `J u` (3) of the rates `u` (n) through `jac` (row-major 3 x n).
pub fn jacobian_apply(jac: &[f64], n: usize, u: &[f64]) -> Vector3<f64> {
    Vector3::from_fn(|r, _| (0..n).map(|k| jac[r * n + k] * u[k]).sum::<f64>())
}

/// Saturation in the null space (after Flacco, De Luca and Khatib 2012): makes `base + u` (n each;
/// `base` None: zero) fit the box `bx` while `J u` stays as close to `target` as the free rates
/// allow. Each rate whose sum leaves its box is held at the edge (or, where `base` alone is
/// outside, adds nothing outward) and `target - J u` is asked of the rates still free (the damped
/// pseudo-inverse of `jac`, row-major 3 x n, restricted to them); repeated while that saturates
/// more (at most n rounds). `base` itself is left as it is.
pub fn fit_in_box(jac: &[f64], n: usize, damping: f64, base: Option<&[f64]>, bx: &[(f64, f64)], target: &Vector3<f64>, u: &mut [f64]) {
    let base_at = |k: usize| base.map_or(0.0, |b| b[k]);
    let mut held = vec![false; n];
    let mut free = jac.to_vec();
    let mut step = vec![0.0; n];
    for _ in 0..n {
        let mut changed = false;
        for k in 0..n {
            let (lo, hi) = bx[k];
            let total = base_at(k) + u[k];
            if !held[k] && (total > hi || total < lo) {
                held[k] = true;
                changed = true;
                (0..3).for_each(|r| free[r * n + k] = 0.0);
            }
            if held[k] {
                let edge = total.clamp(lo.min(base_at(k)), hi.max(base_at(k)));
                u[k] = edge - base_at(k);
            }
        }
        if !changed {
            return;
        }
        let miss = target - jacobian_apply(jac, n, u);
        damped_pinv_apply(&free, n, &miss, damping, &mut step);
        u.iter_mut().zip(&step).for_each(|(v, s)| *v += s);
    }
}

/// The largest factor in (0, 1] that brings every rate of `u` within its segment's `rate_max`
/// (scaling keeps the direction of the command).
pub fn rate_scale(robot: &Robot, u: &[f64]) -> f64 {
    let mut scale: f64 = 1.0;
    for (i, seg) in robot.segments().iter().enumerate() {
        for v in &u[3 * i..3 * i + 3] {
            let a = v.abs();
            if a > seg.rate_max {
                scale = scale.min(seg.rate_max / a);
            }
        }
    }
    scale
}

/// Applies the tendon rate and length limits to `u` (in place) for state `q` over one tick `dt`:
/// first a uniform scaling so no rate exceeds its limit (keeps the direction), then each rate is
/// clipped into its [`rate_box`].
pub fn limit_rates(robot: &Robot, q: &[f64], dt: f64, u: &mut [f64]) {
    let scale = rate_scale(robot, u);
    for (v, (lo, hi)) in u.iter_mut().zip(rate_box(robot, q, dt)) {
        *v = (*v * scale).clamp(lo, hi);
    }
}
