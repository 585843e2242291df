//! Repulsion of the contributing body-point/obstacle pair: the electric field of eq. 11.12 at the
//! closest point subjected to potentials, or the magnetic field of eqs. 11.18-11.26 at the closest
//! point of the continuous backbone (or either point set for both, `contact_points`); mapped to tendon rates by `J_a^+` (eq. 11.14), optionally
//! projected into the null space of the tip task.

use nalgebra::Vector3;

use super::attraction::TipTask;
use super::{Method, NavigatorConfig, Priority};
use crate::control::damped_pinv_apply;
use crate::fields;
use crate::kinematics::{Frames, Robot};
use crate::obstacles::{closest_contacts, Contact, Obstacles};

/// The pair the method's field acts on: the closest point subjected to potentials, or the closest
/// continuous backbone point (taken from `backbone_contacts`, one per obstacle group), as
/// `cfg.contact_points` selects (by default PSPs for electric, the backbone for magnetic).
pub fn contributing_pair(
    robot: &Robot,
    frames: &Frames,
    obstacles: &Obstacles,
    cfg: &NavigatorConfig,
    psp: &[f64],
    backbone_contacts: &[Contact],
) -> Option<Contact> {
    let closest = |cs: &[Contact]| cs.iter().copied().min_by(|a, b| a.clearance.total_cmp(&b.clearance));
    match cfg.method {
        Method::None | Method::Guarded => None,
        _ if cfg.uses_psp() => closest(&closest_contacts(robot, frames, obstacles, psp, false)),
        _ => closest(backbone_contacts),
    }
}

/// Unit vector from the body point of `c` into its obstacle. Normally toward the closest surface
/// point; when the backbone point itself is inside a sphere (its distance to the surface,
/// clearance + body radius, is negative) the closest surface point lies beyond it, outward, so the
/// direction is reversed: it then points to the centre, and every repulsion built on it pushes the
/// body out of the sphere (deep-penetration rule). `fallback` when the two points coincide.
pub fn into_obstacle(c: &Contact, body_radius: f64, fallback: &Vector3<f64>) -> Vector3<f64> {
    let dir = c.surface - c.body;
    let dn = dir.norm();
    if dn <= 1e-12 {
        return *fallback;
    }
    if c.clearance + body_radius < 0.0 {
        -dir / dn
    } else {
        dir / dn
    }
}

/// Repulsive velocity \[m/s\] at the body point of `c` (body radius `body_radius` \[m\]) whose unit
/// tangent is `tangent`; capped at `cfg.repulsion_cap()`.
pub fn repulsive_velocity(cfg: &NavigatorConfig, c: &Contact, body_radius: f64, tangent: &Vector3<f64>, prefer: &Vector3<f64>) -> Vector3<f64> {
    let toward = into_obstacle(c, body_radius, tangent);
    let cap = cfg.repulsion_cap();
    match cfg.method {
        Method::Electric => fields::electric(c.clearance, &(-toward), cfg.eta, cfg.rho0, cap),
        Method::Magnetic => {
            // r_o: from the body surface to the obstacle surface (MIN_DISTANCE long at contact).
            let r_o = toward * c.clearance.max(fields::MIN_DISTANCE);
            fields::saturate(fields::magnetic(&r_o, tangent, cfg.c, cfg.rb, cfg.collinear_tol, prefer), cap)
        }
        Method::None | Method::Guarded => Vector3::zeros(),
    }
}

/// Adds the repulsion of `c` to the tendon rates `out`; returns the repulsive velocity.
pub fn repel(robot: &Robot, frames: &Frames, cfg: &NavigatorConfig, task: &TipTask, goal: &Vector3<f64>, c: &Contact, out: &mut [f64]) -> Vector3<f64> {
    let n3 = robot.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    let pose = robot.pose_jacobian_at(frames, c.sigma, &mut jac);
    let prefer = goal - task.tip.p;
    let v_obs = repulsive_velocity(cfg, c, robot.radius_at(c.sigma), &pose.tangent(), &prefer);
    if v_obs.norm() > 0.0 {
        let mut tmp = vec![0.0; n3];
        damped_pinv_apply(&jac, n3, &v_obs, cfg.damping, &mut tmp);
        if cfg.priority == Priority::Nullspace {
            project_out_tip_task(&task.jac, n3, cfg.damping, &mut tmp);
        }
        for (o, t) in out.iter_mut().zip(&tmp) {
            *o += t;
        }
    }
    v_obs
}

/// `u <- (I - J_e^+ J_e) u`: removes what `u` would do to the tip.
pub(super) fn project_out_tip_task(jac_e: &[f64], n3: usize, damping: f64, u: &mut [f64]) {
    let mut je_u = Vector3::zeros();
    for r in 0..3 {
        je_u[r] = (0..n3).map(|k| jac_e[r * n3 + k] * u[k]).sum();
    }
    let mut back = vec![0.0; n3];
    damped_pinv_apply(jac_e, n3, &je_u, damping, &mut back);
    for (t, b) in u.iter_mut().zip(&back) {
        *t -= b;
    }
}
