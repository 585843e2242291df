//! The project's own navigator (`method = "guarded"`, the default): the tip task first, the body's
//! avoidance in its null space, and a QP safety filter that keeps every guarded body/obstacle pair
//! above the margin.
//!
//! - Nominal command: `u = J_e^+ v_goal + (I - J_e^+ J_e) sum_o J_o^+ v_o`, where `v_o` is the
//!   magnetic-field velocity (eq. 11.18, perpendicular to the backbone, so the body slides around
//!   an obstacle instead of being pushed back along itself) at the closest backbone point of
//!   *every* obstacle within the influence distance, not only the closest one. The null-space
//!   projection keeps the avoidance from pulling the tip off its goal.
//! - Safety: the QP of [`super::qp`] over the barrier rows of [`super::safety`] and the rate/length
//!   box; it alone guards clearance, so the repulsion can stay gentle near goals that sit close to
//!   obstacles (where the chapter's sum of fields stalls).

use nalgebra::Vector3;

use super::attraction::TipTask;
use super::NavigatorConfig;
use crate::control::damped_pinv_apply;
use crate::fields;
use crate::kinematics::{Frames, Robot};
use crate::obstacles::Contact;

/// Adds the null-space avoidance of every contact within `rb` to `out`; returns the summed
/// repulsive velocity and the closest contributing contact. `frozen` (3N or empty): tendons held
/// fixed, whose Jacobian columns are removed.
#[allow(clippy::too_many_arguments)]
pub fn avoid(
    robot: &Robot,
    frames: &Frames,
    cfg: &NavigatorConfig,
    task: &TipTask,
    goal: &Vector3<f64>,
    contacts: &[Contact],
    frozen: &[bool],
    out: &mut [f64],
) -> (Vector3<f64>, Option<Contact>) {
    let n3 = robot.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    let mut sum = vec![0.0; n3];
    let mut tmp = vec![0.0; n3];
    let mut v_total = Vector3::zeros();
    let mut closest: Option<Contact> = None;
    let prefer = goal - task.tip.p;
    for c in contacts.iter().filter(|c| c.clearance < cfg.rb) {
        let pose = robot.pose_jacobian_at(frames, c.sigma, &mut jac);
        super::attraction::remove_columns(&mut jac, n3, frozen);
        let dir = c.surface - c.body;
        let dn = dir.norm();
        let tangent = pose.tangent();
        let toward = if dn > 1e-12 { dir / dn } else { tangent };
        let r_o = toward * c.clearance.max(fields::MIN_DISTANCE);
        let v = fields::saturate(fields::magnetic(&r_o, &tangent, cfg.c, cfg.rb, cfg.collinear_tol, &prefer), cfg.max_repulsive_speed);
        if v.norm() == 0.0 {
            continue;
        }
        damped_pinv_apply(&jac, n3, &v, cfg.damping, &mut tmp);
        sum.iter_mut().zip(&tmp).for_each(|(s, t)| *s += t);
        v_total += v;
        if closest.is_none_or(|b| c.clearance < b.clearance) {
            closest = Some(*c);
        }
    }
    super::repulsion::project_out_tip_task(&task.jac, n3, cfg.damping, &mut sum);
    out.iter_mut().zip(&sum).for_each(|(o, s)| *o += s);
    (v_total, closest)
}
