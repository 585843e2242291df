//! Safe mode: what the navigator commands when the estimate cannot be trusted (not ready, or
//! flagged by the estimator's health monitor). The tip task is off; the body is guarded on a
//! dead-reckoned state (the last trusted estimate integrated with the commands since).
//!
//! - Hold: nothing within `safe_distance` and no safety barrier active: zero rates, exactly.
//! - Retreat: otherwise, every body point closer than `safe_distance` to an obstacle is pushed
//!   straight away from it at up to `max_repulsive_speed` (growing linearly as the clearance
//!   shrinks), mapped to tendon rates with the damped pseudo-inverse of its Jacobian, and the
//!   result goes through the guarded navigator's QP safety filter (barriers that account for the
//!   obstacles' velocities) and the tendon limits: an approaching obstacle is backed away from.

use nalgebra::Vector3;

use super::NavigatorConfig;
use crate::control::damped_pinv_apply;
use crate::kinematics::{Frames, Robot};
use crate::obstacles::{Contact, Obstacles};

/// Closing speed beyond its uncertainty (the sensed velocity along the line to the body minus
/// the velocity's uncertainty) above which an obstacle is sensed to approach its closest body
/// point at the start \[m/s\].
pub const APPROACH_SPEED: f64 = 0.001;

/// Whether obstacle group `g` is sensed to close in on the body point of `c` faster than
/// [`APPROACH_SPEED`] beyond the uncertainty of its velocity: a sphere by its velocity, the cloud
/// by the motion of its point nearest to that body point. An obstacle whose velocity is not yet
/// known (uncertainty at the speed bound) is not sensed to approach.
pub fn approaching(obstacles: &Obstacles, g: usize, c: &Contact) -> bool {
    let dir = c.body - c.surface;
    let dn = dir.norm();
    if !(dn > 1e-12 && c.clearance.is_finite()) {
        return false;
    }
    let (v, error) = if g < obstacles.spheres.len() {
        (obstacles.velocity(g), obstacles.speed_uncertainty(g))
    } else {
        obstacles.points.nearest_k_moving(&c.body, 1).first().map_or((Vector3::zeros(), 0.0), |(_, _, m)| (m.velocity, m.uncertainty))
    };
    // The closing speed that is certain: the robot at rest on an estimate never trusted moves
    // for an approach its sensors show, not for one they cannot yet rule out (a sphere just seen,
    // a map cluster's first frames). Moving on that worst case at the start swung the body into
    // the obstacles beside it (near-base-4242-0081: -6.9 mm within 6 ticks of the start).
    v.dot(&(dir / dn)) - error > APPROACH_SPEED
}

/// Adds the retreat rates of every contact closer than `safe_distance` to `out`; returns the
/// summed body velocity and the closest such contact. `frozen` (3N or empty): tendons held fixed.
pub fn retreat(
    robot: &Robot,
    frames: &Frames,
    cfg: &NavigatorConfig,
    contacts: &[Contact],
    frozen: &[bool],
    out: &mut [f64],
) -> (Vector3<f64>, Option<Contact>) {
    let n3 = robot.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    let mut tmp = vec![0.0; n3];
    let mut v_total = Vector3::zeros();
    let mut closest: Option<Contact> = None;
    for c in contacts.iter().filter(|c| c.clearance < cfg.safe_distance) {
        let dir = c.body - c.surface;
        let dn = dir.norm();
        if dn < 1e-12 {
            continue;
        }
        // Inside the obstacle the nearest surface point lies outward: away is toward it.
        let away = if c.clearance < 0.0 { -dir / dn } else { dir / dn };
        let v = away * cfg.max_repulsive_speed * (1.0 - c.clearance / cfg.safe_distance).clamp(0.0, 1.0);
        robot.pose_jacobian_at(frames, c.sigma, &mut jac);
        super::attraction::remove_columns(&mut jac, n3, frozen);
        damped_pinv_apply(&jac, n3, &v, cfg.damping, &mut tmp);
        out.iter_mut().zip(&tmp).for_each(|(o, t)| *o += t);
        v_total += v;
        if closest.is_none_or(|b| c.clearance < b.clearance) {
            closest = Some(*c);
        }
    }
    (v_total, closest)
}
