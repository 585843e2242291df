//! Attraction at the end effector (eqs. 11.10-11.11) mapped to tendon rates by `J_e^+`.

use nalgebra::Vector3;

use super::NavigatorConfig;
use crate::control::damped_pinv_apply;
use crate::fields;
use crate::kinematics::{Frames, Pose, Robot};

/// The tip task of one tick: its pose, Jacobian (3 x 3N, row-major) and attractive velocity.
pub struct TipTask {
    pub tip: Pose,
    pub jac: Vec<f64>,
    pub v_goal: Vector3<f64>,
}

/// Computes the tip task and writes `J_e^+ v_goal` into `out` (3N). `frozen` (3N or empty): the
/// tendons held fixed, whose Jacobian columns are removed (the others take over their share).
#[allow(clippy::too_many_arguments)]
pub fn attract(
    robot: &Robot,
    frames: &Frames,
    cfg: &NavigatorConfig,
    goal: &Vector3<f64>,
    goal_velocity: &Vector3<f64>,
    frozen: &[bool],
    out: &mut [f64],
) -> TipTask {
    let n3 = robot.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    let tip = robot.pose_jacobian_at(frames, robot.n_segments() as f64, &mut jac);
    remove_columns(&mut jac, n3, frozen);
    let ff = if cfg.feedforward { *goal_velocity } else { Vector3::zeros() };
    let v_goal = fields::attractive(&tip.p, goal, &ff, cfg.gain, cfg.max_tip_speed);
    damped_pinv_apply(&jac, n3, &v_goal, cfg.damping, out);
    TipTask { tip, jac, v_goal }
}

/// Zeroes the columns `frozen` (3N or empty) of a row-major 3 x n3 Jacobian: a damped
/// pseudo-inverse of the result commands them exactly zero.
pub fn remove_columns(jac: &mut [f64], n3: usize, frozen: &[bool]) {
    for (j, _) in frozen.iter().enumerate().filter(|(j, f)| **f && *j < n3) {
        for r in 0..jac.len() / n3 {
            jac[r * n3 + j] = 0.0;
        }
    }
}

/// Makes the tip task's rates `out` (3N) respect the deviation limits without giving up the tip
/// velocity `v_goal`: each tendon whose rate leaves its bound in `bx` (3N, rates \[m/s\], each
/// holding 0, as [`crate::control::deviation_box_within`] gives) is held at the bound and the tip
/// velocity it no longer gives is asked of the tendons still free
/// ([`crate::control::fit_in_box`] with the tip Jacobian `jac`, 3 x 3N). Clipping a tendon at its
/// limit alone turns the tip off its goal.
pub fn fit_task(jac: &[f64], n3: usize, damping: f64, v_goal: &Vector3<f64>, bx: &[(f64, f64)], out: &mut [f64]) {
    crate::control::fit_in_box(jac, n3, damping, None, bx, v_goal, out);
}

/// The default robot's tip Jacobian (3 x 9, row-major) at `q`, for the tests here and in
/// [`super::guarded`].
#[cfg(test)]
pub(super) fn default_tip_jacobian(q: &[f64; 9]) -> (Robot, Vec<f64>) {
    let r = Robot::default_robot();
    let frames = r.frames(q, true);
    let mut jac = vec![0.0; 27];
    r.pose_jacobian_at(&frames, 3.0, &mut jac);
    (r, jac)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tip task that drives tendon 0 into its limit: held there, the others take over, and the
    /// tip still moves as asked, where clipping alone turns it.
    #[test]
    fn the_tip_task_fits_the_limits_and_keeps_its_tip_velocity() {
        let (_, jac) = default_tip_jacobian(&[0.003, -0.001, 0.002, 0.001, 0.0, -0.002, 0.002, -0.001, 0.0]);
        let n3 = 9;
        let v_goal = Vector3::new(0.01, -0.004, 0.002);
        let mut out = vec![0.0; n3];
        damped_pinv_apply(&jac, n3, &v_goal, 0.0, &mut out);
        let mut bx = vec![(-1.0, 1.0); n3];
        let k = (0..n3).max_by(|a, b| out[*a].abs().total_cmp(&out[*b].abs())).unwrap();
        bx[k] = if out[k] > 0.0 { (-1.0, 0.2 * out[k]) } else { (0.2 * out[k], 1.0) };
        let tip = |u: &[f64]| crate::control::jacobian_apply(&jac, n3, u);
        let clipped: Vec<f64> = out.iter().zip(&bx).map(|(v, (lo, hi))| v.clamp(*lo, *hi)).collect();
        assert!((tip(&clipped) - v_goal).norm() > 1e-3 * v_goal.norm(), "clipping alone should turn the tip");
        fit_task(&jac, n3, 0.0, &v_goal, &bx, &mut out);
        assert!(out.iter().zip(&bx).all(|(v, (lo, hi))| *lo - 1e-12 <= *v && *v <= *hi + 1e-12), "{out:?}");
        assert!((tip(&out) - v_goal).norm() < 1e-9, "the fitted task misses by {}", (tip(&out) - v_goal).norm());
    }

    #[test]
    fn a_task_inside_the_limits_is_left_as_it_is() {
        let (_, jac) = default_tip_jacobian(&[0.0; 9]);
        let before: Vec<f64> = (0..9).map(|k| 1e-3 * k as f64).collect();
        let mut after = before.clone();
        fit_task(&jac, 9, 0.002, &Vector3::new(0.01, 0.0, 0.0), &[(-0.02, 0.02); 9], &mut after);
        assert_eq!(before, after);
    }
}
