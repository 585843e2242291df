//! The project's own navigator (`method = "guarded"`, the default): the tip task first, the body's
//! avoidance in its null space, and a QP safety filter that keeps every guarded body/obstacle pair
//! above the margin.
//!
//! - Nominal command: `u = J_e^+ v_goal + (I - J_e^+ J_e) sum_o J_o^+ v_o`, where `v_o` is the
//!   magnetic-field velocity (eq. 11.18, perpendicular to the backbone, so the body slides around
//!   an obstacle instead of being pushed back along itself) at the closest backbone point of
//!   *every* obstacle within the influence distance, not only the closest one. The null-space
//!   projection keeps the avoidance from pulling the tip off its goal, and it stays a null-space
//!   motion at the tendon limits: a tendon the avoidance would drive past its limit is held at
//!   the limit and the rest of the avoidance re-projected on the other tendons (saturation in the
//!   null space, after Flacco, De Luca and Khatib 2012), so clipping never moves the tip.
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

/// Adds the null-space avoidance of every contact within `rb` to `out` (fitted to the rate box
/// `bx` when given, see [`fit_null_space`]); returns the summed repulsive velocity and the
/// closest contributing contact. `frozen` (3N or empty): tendons held fixed, whose Jacobian
/// columns are removed.
#[allow(clippy::too_many_arguments)]
pub fn avoid(
    robot: &Robot,
    frames: &Frames,
    cfg: &NavigatorConfig,
    task: &TipTask,
    goal: &Vector3<f64>,
    contacts: &[Contact],
    bx: Option<&[(f64, f64)]>,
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
    let weight = near_goal_weight(prefer.norm(), cfg.null_space_goal_radius);
    for c in contacts.iter().filter(|c| c.clearance < cfg.rb && weight > 0.0) {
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
    if weight < 1.0 {
        sum.iter_mut().for_each(|s| *s *= weight);
        v_total *= weight;
    }
    super::repulsion::project_out_tip_task(&task.jac, n3, cfg.damping, &mut sum);
    if cfg.null_space_rate > 0.0 {
        scale_to_rates(robot, cfg.null_space_rate, &mut sum);
    }
    if let Some(bx) = bx {
        fit_null_space(&task.jac, n3, cfg.damping, out, bx, &mut sum);
    }
    out.iter_mut().zip(&sum).for_each(|(o, s)| *o += s);
    (v_total, closest)
}

/// Weight of the null-space avoidance at tip error `error` \[m\]: 0 within `radius` \[m\] of the
/// goal, rising linearly to 1 at twice it (continuous, so the command does not chatter at the
/// edge); 1 everywhere when `radius` is 0. Why: near the goal the tip task is small and the
/// avoidance, a curl field that slides the body sideways, drives the redundancy along the
/// obstacle until the barrier rows bind and the filter takes the motion out of the tip: the tip
/// drifts off a goal whose configuration is clear. There the safety filter alone guards the body.
pub fn near_goal_weight(error: f64, radius: f64) -> f64 {
    if radius > 0.0 {
        ((error - radius) / radius).clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// Scales `null` (3N) uniformly so that no tendon's rate exceeds `fraction` of its segment's
/// rate limit (a scaled null-space motion is still one; clipping each tendon is not).
pub fn scale_to_rates(robot: &Robot, fraction: f64, null: &mut [f64]) {
    let mut scale = 1.0f64;
    for (i, seg) in robot.segments().iter().enumerate() {
        for v in &null[3 * i..3 * i + 3] {
            if v.abs() * scale > fraction * seg.rate_max {
                scale = fraction * seg.rate_max / v.abs();
            }
        }
    }
    if scale < 1.0 {
        null.iter_mut().for_each(|v| *v *= scale);
    }
}

/// Whether the filtered command `with` (tip task plus null-space avoidance, 3N) should give way
/// to `without`, the filtered tip task alone (3N): its tip velocity (`jac`, 3 x 3N) misses the
/// task's `v_goal` by more than `|v_goal|` beyond what `without` misses by. Why: the avoidance
/// is a null-space motion only until the filter takes part of it back; the QP's answer is the
/// command closest to the nominal one in tendon space, so an avoidance that runs into a barrier
/// row is cut by rates that move the tip, and one scaled to the rate limits near the base, far
/// larger than the tip task's, swings the tip off by more than the task asks (near-base cases:
/// 190 mm/s away from a goal 10 mm off, 17 mm in one tick from one 0.7 mm off). The filter alone
/// guards the clearance either way; the margin of `|v_goal|` keeps the avoidance wherever it
/// only slows the tip (it keeps a body that slides along a sphere off the barrier).
pub fn avoidance_costs_tip(jac: &[f64], n3: usize, v_goal: &Vector3<f64>, with: &[f64], without: &[f64]) -> bool {
    let miss = |u: &[f64]| (crate::control::jacobian_apply(jac, n3, u) - v_goal).norm();
    miss(without) < miss(with) - v_goal.norm()
}

/// Makes the null-space term `null` (3N) fit the rate box `bx` beside the tip task's rates
/// `task` (3N) without moving the tip: each tendon the sum would drive out of its box is held at
/// the box edge, and what that does to the tip is taken back by the tendons still free (the
/// damped pseudo-inverse of the tip Jacobian `jac` (3 x 3N) restricted to them); repeated while
/// that saturates more (at most 3N rounds). The tip task itself is left as it is.
pub fn fit_null_space(jac: &[f64], n3: usize, damping: f64, task: &[f64], bx: &[(f64, f64)], null: &mut [f64]) {
    crate::control::fit_in_box(jac, n3, damping, Some(task), bx, &Vector3::zeros(), null);
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::Robot;

    /// A null-space term that drives tendon 0 into its limit: held there, the rest re-projected,
    /// and the tip does not move (J null = 0), while without the fit, clipping moves it.
    #[test]
    fn the_null_space_term_fits_the_box_without_moving_the_tip() {
        let (_, jac) = super::super::attraction::default_tip_jacobian(&[0.003, -0.001, 0.002, 0.001, 0.0, -0.002, 0.002, -0.001, 0.0]);
        let n3 = 9;
        let mut null: Vec<f64> = (0..n3).map(|k| 0.01 * ((k as f64 * 1.7).sin())).collect();
        null[0] = 0.015;
        super::super::repulsion::project_out_tip_task(&jac, n3, 0.0, &mut null);
        let task = vec![0.0; n3];
        let mut bx = vec![(-0.02, 0.02); n3];
        bx[0] = (-0.02, 0.0);
        let tip = |u: &[f64]| crate::control::jacobian_apply(&jac, n3, u).amax();
        let clipped: Vec<f64> = null.iter().zip(&bx).map(|(n, (lo, hi))| n.clamp(*lo, *hi)).collect();
        assert!(tip(&clipped) > 1e-4, "clipping alone should move the tip ({})", tip(&clipped));
        let mut fitted = null.clone();
        fit_null_space(&jac, n3, 0.0, &task, &bx, &mut fitted);
        assert!(fitted.iter().zip(&bx).all(|(n, (lo, hi))| *lo - 1e-12 <= *n && *n <= *hi + 1e-12), "{fitted:?}");
        assert!(tip(&fitted) < 1e-9, "the fitted term moves the tip by {}", tip(&fitted));
        assert!(fitted.iter().map(|v| v.abs()).sum::<f64>() > 1e-3, "the fit should keep some avoidance");
    }

    #[test]
    fn the_avoidance_gives_way_only_where_filtered_it_moves_the_tip_more_than_the_task_asks() {
        let (_, jac) = super::super::attraction::default_tip_jacobian(&[0.003, -0.001, 0.002, 0.001, 0.0, -0.002, 0.002, -0.001, 0.0]);
        let n3 = 9;
        let v_goal = Vector3::new(0.01, 0.0, 0.0);
        let mut task = vec![0.0; n3];
        damped_pinv_apply(&jac, n3, &v_goal, 0.0, &mut task);
        // Tendon rates that move the tip by `v` [m/s].
        let moving = |v: Vector3<f64>| {
            let mut u = vec![0.0; n3];
            damped_pinv_apply(&jac, n3, &v, 0.0, &mut u);
            u.iter().zip(&task).map(|(a, b)| a + b).collect::<Vec<f64>>()
        };
        // Filtered, the sum drives the tip 30 mm/s backwards: it gives way to the task alone.
        assert!(avoidance_costs_tip(&jac, n3, &v_goal, &moving(Vector3::new(-0.03, 0.0, 0.0)), &task));
        // Sideways by half the task's speed: kept.
        assert!(!avoidance_costs_tip(&jac, n3, &v_goal, &moving(Vector3::new(0.0, 0.005, 0.0)), &task));
        // The task alone is held back too (blocked at the barrier): the sum is judged against it.
        let blocked = moving(Vector3::new(-0.01, 0.0, 0.0));
        assert!(!avoidance_costs_tip(&jac, n3, &v_goal, &moving(Vector3::new(-0.01, 0.008, 0.0)), &blocked));
        // A null-space sum moves the tip as the task does: kept.
        assert!(!avoidance_costs_tip(&jac, n3, &v_goal, &task, &task));
    }

    #[test]
    fn a_term_inside_the_box_is_left_as_it_is() {
        let (_, jac) = super::super::attraction::default_tip_jacobian(&[0.0; 9]);
        let before: Vec<f64> = (0..9).map(|k| 1e-3 * k as f64).collect();
        let mut after = before.clone();
        fit_null_space(&jac, 9, 0.002, &[0.0; 9], &[(-0.02, 0.02); 9], &mut after);
        assert_eq!(before, after);
    }

    /// A null-space term far past the rate limits (a body point near the base barely moves with
    /// the tendons): scaled as a whole to the limit, its direction and so its null-space property
    /// kept, where clipping each tendon moves the tip.
    #[test]
    fn an_avoidance_past_the_rate_limits_is_scaled_not_clipped() {
        let (r, jac) = super::super::attraction::default_tip_jacobian(&[0.003, -0.001, 0.002, 0.001, 0.0, -0.002, 0.002, -0.001, 0.0]);
        let mut null: Vec<f64> = (0..9).map(|k| 0.5 * ((k as f64 * 1.3).cos())).collect();
        super::super::repulsion::project_out_tip_task(&jac, 9, 0.0, &mut null);
        let tip = |u: &[f64]| crate::control::jacobian_apply(&jac, 9, u).amax();
        let rate = r.segments()[0].rate_max;
        assert!(null.iter().any(|v| v.abs() > 10.0 * rate), "the test term should be far past the limits");
        let clipped: Vec<f64> = null.iter().map(|v| v.clamp(-rate, rate)).collect();
        assert!(tip(&clipped) > 1e-3, "clipping should move the tip ({})", tip(&clipped));
        let mut scaled = null.clone();
        scale_to_rates(&r, 0.5, &mut scaled);
        let largest = scaled.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((largest - 0.5 * rate).abs() < 1e-12, "{largest}");
        let ratio = scaled[0] / null[0];
        assert!(scaled.iter().zip(&null).all(|(s, n)| (s - ratio * n).abs() < 1e-12), "the direction changed");
        assert!(tip(&scaled) < 1e-9, "the scaled term moves the tip by {}", tip(&scaled));
        // Within the limits: unchanged.
        let big = null.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let small: Vec<f64> = null.iter().map(|v| v * 0.1 * rate / big).collect();
        let mut kept = small.clone();
        scale_to_rates(&r, 0.5, &mut kept);
        assert_eq!(kept, small);
    }

    #[test]
    fn the_avoidance_fades_out_near_the_goal() {
        assert_eq!(near_goal_weight(0.004, 0.01), 0.0);
        assert_eq!(near_goal_weight(0.01, 0.01), 0.0);
        assert!((near_goal_weight(0.015, 0.01) - 0.5).abs() < 1e-12);
        assert_eq!(near_goal_weight(0.03, 0.01), 1.0);
        assert_eq!(near_goal_weight(0.001, 0.0), 1.0);
        // Over a whole command: a sphere within the influence distance adds nothing 2 mm from
        // the goal, and adds avoidance 30 mm from it (and with the radius 0, 2 mm from it).
        let r = Robot::default_robot();
        let q = [0.003, -0.001, -0.002, 0.001, 0.002, -0.003, 0.002, -0.001, -0.001];
        let frames = r.frames(&q, true);
        let tip = r.pose(&q, 3.0).unwrap().p;
        let body = r.pose(&q, 1.5).unwrap().p;
        let sphere = crate::obstacles::Sphere::new(body + Vector3::new(0.02, 0.0, 0.0), 0.005);
        let obs = crate::obstacles::Obstacles { spheres: vec![sphere], points: Default::default() };
        let contacts = crate::obstacles::closest_contacts(&r, &frames, &obs, &r.backbone_sigmas(10), true);
        let added = |offset: f64, radius: f64| {
            let cfg = NavigatorConfig { null_space_goal_radius: radius, ..NavigatorConfig::default() };
            let goal = tip + Vector3::new(0.0, offset, 0.0);
            let mut out = vec![0.0; 9];
            let task = super::super::attraction::attract(&r, &frames, &cfg, &goal, &Vector3::zeros(), &[], &mut out);
            let before = out.clone();
            let (v, _) = avoid(&r, &frames, &cfg, &task, &goal, &contacts, None, &[], &mut out);
            (v.norm(), out.iter().zip(&before).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max))
        };
        assert_eq!(added(0.002, 0.01), (0.0, 0.0));
        assert!(added(0.03, 0.01).1 > 0.0 && added(0.03, 0.01).0 > 0.0);
        assert!(added(0.002, 0.0).1 > 0.0);
    }
}
