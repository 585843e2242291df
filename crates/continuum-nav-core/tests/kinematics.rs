//! Kinematics against independent references: central finite differences, the closed-form
//! single arc, the tendon-length identity integrated numerically, orthonormality, continuity.

use continuum_nav_core::kinematics::{arc_pose, Robot, Segment, TENDON_ANGLES};
use nalgebra::{Matrix3, Vector3};
use proptest::prelude::*;

fn robot() -> Robot {
    Robot::default_robot()
}

/// Tendon states within the limits; `scale` shrinks them toward straight.
fn q_strategy(n3: usize) -> impl Strategy<Value = Vec<f64>> {
    (prop::collection::vec(-0.015f64..0.015, n3), prop_oneof![Just(1.0), Just(1e-3), Just(1e-6), Just(0.0)])
        .prop_map(|(q, s)| q.into_iter().map(|v| v * s).collect())
}

fn fd_jacobian(r: &Robot, q: &[f64], sigma: f64, h: f64) -> Vec<f64> {
    let n3 = r.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    for k in 0..n3 {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[k] += h;
        qm[k] -= h;
        let d = (r.pose(&qp, sigma).unwrap().p - r.pose(&qm, sigma).unwrap().p) / (2.0 * h);
        for row in 0..3 {
            jac[row * n3 + k] = d[row];
        }
    }
    jac
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn jacobian_matches_central_differences(q in q_strategy(9), sigma in 0.0f64..=3.0) {
        let r = robot();
        let jac = r.jacobian(&q, sigma).unwrap();
        let fd = fd_jacobian(&r, &q, sigma, 1e-6);
        let scale = fd.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for (a, b) in jac.iter().zip(&fd) {
            prop_assert!((a - b).abs() < 1e-6 * scale, "analytic {a} vs fd {b} at sigma {sigma}");
        }
    }

    #[test]
    fn rotation_stays_orthonormal(q in q_strategy(9), sigma in 0.0f64..=3.0) {
        let r = robot().pose(&q, sigma).unwrap().r;
        prop_assert!((r.transpose() * r - Matrix3::identity()).amax() < 1e-13);
        prop_assert!((r.determinant() - 1.0).abs() < 1e-13);
    }

    #[test]
    fn config_tendons_round_trip(q in q_strategy(9)) {
        let r = robot();
        let back = r.tendons(&r.config(&q).unwrap()).unwrap();
        for (a, b) in q.iter().zip(&back) {
            prop_assert!((a - b).abs() < 1e-15);
        }
    }

    #[test]
    fn tendon_paths_have_length_l_plus_q(q in prop::collection::vec(-0.015f64..0.015, 3)) {
        // The tendon j runs at offset d along direction t_j of the (twist-free) body frame; its
        // length, integrated by the chord sum of 4000 samples, must be L + q_j.
        let seg = Segment::new(0.1, 0.01, 0.012);
        let r = Robot::new(vec![seg]).unwrap();
        let m = 4000;
        for (j, t) in TENDON_ANGLES.iter().enumerate() {
            let off = Vector3::new(t.cos(), t.sin(), 0.0) * seg.tendon_offset;
            let pts: Vec<Vector3<f64>> = (0..=m)
                .map(|k| {
                    let p = r.pose(&q, k as f64 / m as f64).unwrap();
                    p.p + p.r * off
                })
                .collect();
            let len: f64 = pts.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            prop_assert!((len - (seg.length + q[j])).abs() < 1e-8, "tendon {j}: {len} vs {}", seg.length + q[j]);
        }
    }

    #[test]
    fn single_arc_matches_closed_form(theta in 1e-4f64..2.5, phi in -3.1f64..3.1, s in 0.05f64..0.2) {
        // p = s/theta (cos phi (1 - cos theta), sin phi (1 - cos theta), sin theta) and
        // R = Rz(phi) Ry(theta) Rz(-phi), written out with trigonometry.
        let a = arc_pose(theta * phi.cos(), theta * phi.sin(), s, false).pose;
        let k = s / theta;
        // 1 - cos(theta) as 2 sin^2(theta/2): the difference loses ~1e-8 of its value at theta =
        // 1e-4 (cancellation), which is 5e-14 m of the reference here, beyond the tolerance.
        let one_minus_cos = 2.0 * (0.5 * theta).sin().powi(2);
        let p = Vector3::new(k * phi.cos() * one_minus_cos, k * phi.sin() * one_minus_cos, k * theta.sin());
        prop_assert!((a.p - p).norm() < 1e-14);
        let rz = |a: f64| Matrix3::new(a.cos(), -a.sin(), 0.0, a.sin(), a.cos(), 0.0, 0.0, 0.0, 1.0);
        let ry = Matrix3::new(theta.cos(), 0.0, theta.sin(), 0.0, 1.0, 0.0, -theta.sin(), 0.0, theta.cos());
        prop_assert!((a.r - rz(phi) * ry * rz(-phi)).amax() < 1e-14);
    }

    #[test]
    fn continuity_through_straight(dir in 0.0f64..std::f64::consts::TAU, sigma in 0.1f64..=3.0) {
        // Poses and Jacobians approach the straight values linearly in the bend, from any
        // direction: no jump, no NaN at theta -> 0.
        let r = robot();
        let zero = vec![0.0; 9];
        let j0 = r.jacobian(&zero, sigma).unwrap();
        prop_assert!(j0.iter().all(|v| v.is_finite()));
        for eps in [1e-3, 1e-6, 1e-9, 1e-12] {
            let mut q = zero.clone();
            q[0] = eps * dir.cos();
            q[1] = eps * dir.sin();
            q[3] = -eps * dir.sin();
            let jq = r.jacobian(&q, sigma).unwrap();
            let dp = (r.pose(&q, sigma).unwrap().p - r.pose(&zero, sigma).unwrap().p).norm();
            let dj = jq.iter().zip(&j0).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            prop_assert!(dp < 100.0 * eps && dj < 1e4 * eps + 1e-12, "eps {eps}: dp {dp} dj {dj}");
        }
    }
}

#[test]
fn sigma_at_segment_boundary_is_continuous() {
    let r = robot();
    let q = vec![0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003];
    for i in 1..3 {
        let s = i as f64;
        let a = r.pose(&q, s - 1e-12).unwrap();
        let b = r.pose(&q, s).unwrap();
        assert!((a.p - b.p).norm() < 1e-12 && (a.r - b.r).amax() < 1e-10);
    }
}

#[test]
fn jacobian_of_a_point_ignores_later_segments() {
    let r = robot();
    let q = vec![0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003];
    let j = r.jacobian(&q, 1.5).unwrap();
    for row in 0..3 {
        for c in 6..9 {
            assert_eq!(j[row * 9 + c], 0.0);
        }
    }
}

#[test]
fn arc_through_inverts_a_single_arc() {
    let r = robot();
    let q = vec![0.006, -0.004, 0.001, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let f = r.frames(&q, false);
    let tip = f.base(1).p;
    let back = r.arc_through(f.base(0), 0, &tip);
    for j in 0..3 {
        assert!((back[j] - q[j]).abs() < 1e-12, "{back:?}");
    }
}
