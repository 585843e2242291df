//! The safety margin sized at run time from the estimator's covariance: the rows keep the
//! *estimated* backbone `barrier_margin` clear, so the true backbone is clear by that minus the
//! estimate's error (docs/safety.md, item 4). The error bound used is `sigmas` standard
//! deviations of the backbone position, `sqrt(trace(J P J^T))` (J the 3 x 3N position Jacobian,
//! P the tendon-state covariance; the trace bounds the largest eigenvalue), at every half segment,
//! the largest of them.

use nalgebra::DMatrix;

use crate::kinematics::Robot;

/// Body coordinates checked per segment (its middle and its tip).
pub const POINTS_PER_SEGMENT: usize = 2;

/// `sigmas` standard deviations of the estimated backbone's position \[m\], the largest over
/// [`POINTS_PER_SEGMENT`] points per segment, for the state `q` (3N) with covariance `p`
/// (3N x 3N). 0 for a covariance of another size or with a non-finite entry.
pub fn estimate_error(robot: &Robot, q: &[f64], p: &DMatrix<f64>, sigmas: f64) -> f64 {
    let n3 = robot.n_tendons();
    if p.nrows() != n3 || p.ncols() != n3 || q.len() != n3 || p.iter().any(|v| !v.is_finite()) {
        return 0.0;
    }
    let frames = robot.frames(q, true);
    let mut jac = vec![0.0; 3 * n3];
    let mut worst: f64 = 0.0;
    for k in 1..=robot.n_segments() * POINTS_PER_SEGMENT {
        let sigma = k as f64 / POINTS_PER_SEGMENT as f64;
        robot.pose_jacobian_at(&frames, sigma, &mut jac);
        let mut trace = 0.0;
        for row in 0..3 {
            let j = &jac[row * n3..(row + 1) * n3];
            for a in 0..n3 {
                if j[a] == 0.0 {
                    continue;
                }
                for (b, jb) in j.iter().enumerate() {
                    trace += j[a] * p[(a, b)] * jb;
                }
            }
        }
        worst = worst.max(trace.max(0.0).sqrt());
    }
    sigmas * worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_a_monte_carlo_of_the_backbone_under_the_covariance() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let r = Robot::default_robot();
        let q = vec![0.002, -0.001, -0.001, -0.001, 0.0005, 0.0005, 0.0, 0.001, -0.001];
        let s = 2e-4;
        let p = DMatrix::<f64>::identity(9, 9) * (s * s);
        let bound = estimate_error(&r, &q, &p, 1.0);
        // Monte Carlo of the RMS position error at every checked point: the largest is the bound
        // (first order, so within a few per cent at this small spread).
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut worst: f64 = 0.0;
        for k in 1..=6 {
            let sigma = k as f64 / 2.0;
            let p0 = r.pose(&q, sigma).unwrap().p;
            let mut ss = 0.0;
            for _ in 0..4000 {
                let dq: Vec<f64> = q.iter().map(|v| v + s * <StandardNormal as Distribution<f64>>::sample(&StandardNormal, &mut rng)).collect();
                ss += (r.pose(&dq, sigma).unwrap().p - p0).norm_squared();
            }
            worst = worst.max((ss / 4000.0).sqrt());
        }
        assert!((worst / bound - 1.0).abs() < 0.05, "{worst} vs {bound}");
        assert_eq!(estimate_error(&r, &q, &DMatrix::zeros(3, 3), 3.0), 0.0);
    }
}
