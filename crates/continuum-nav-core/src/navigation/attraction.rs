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
