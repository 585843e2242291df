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

/// Computes the tip task and writes `J_e^+ v_goal` into `out` (3N).
pub fn attract(robot: &Robot, frames: &Frames, cfg: &NavigatorConfig, goal: &Vector3<f64>, goal_velocity: &Vector3<f64>, out: &mut [f64]) -> TipTask {
    let n3 = robot.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    let tip = robot.pose_jacobian_at(frames, robot.n_segments() as f64, &mut jac);
    let ff = if cfg.feedforward { *goal_velocity } else { Vector3::zeros() };
    let v_goal = fields::attractive(&tip.p, goal, &ff, cfg.gain, cfg.max_tip_speed);
    damped_pinv_apply(&jac, n3, &v_goal, cfg.damping, out);
    TipTask { tip, jac, v_goal }
}
