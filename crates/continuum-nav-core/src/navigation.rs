//! The reactive navigator of section 11.3: attraction at the tip plus the repulsion of the
//! closest body-point/obstacle pair, electric or magnetic, mapped to tendon rates by eq. 11.14,
//! then an optional safety filter and the tendon limits.

use nalgebra::Vector3;

use crate::control::{damped_pinv_apply, limit_rates, rate_box};
use crate::error::{check_finite, invalid, Result};
use crate::fields;
use crate::kinematics::Robot;
use crate::obstacles::{closest_contact, contact_at, Contact, Obstacles};
use crate::scenario::{Method, NavigatorSpec, Priority};

/// What one command did, for logging and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandInfo {
    /// Attractive tip velocity [m/s].
    pub v_goal: Vector3<f64>,
    /// Repulsive velocity of the contributing body point [m/s].
    pub v_obs: Vector3<f64>,
    /// The contributing pair (closest PSP for electric, closest backbone point for magnetic).
    pub contact: Option<Contact>,
    /// Whether the safety filter changed the command.
    pub filtered: bool,
}

/// Reactive navigator.
#[derive(Debug, Clone)]
pub struct Navigator {
    robot: Robot,
    pub spec: NavigatorSpec,
    pub goal: Vector3<f64>,
    pub goal_velocity: Vector3<f64>,
    pub dt: f64,
    psp: Vec<f64>,
    dense: Vec<f64>,
}

impl Navigator {
    pub fn new(robot: Robot, spec: NavigatorSpec, goal: Vector3<f64>, dt: f64) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid("dt", "a positive finite tick length [s]", dt));
        }
        check_finite("goal", goal.as_slice())?;
        if spec.psp_per_segment == 0 {
            return Err(invalid("psp_per_segment", "a positive count", 0));
        }
        let n = robot.n_segments();
        // PSPs: `psp_per_segment` points evenly spread along each segment, its tip included.
        let m = spec.psp_per_segment;
        let psp = (0..n).flat_map(|i| (1..=m).map(move |k| i as f64 + k as f64 / m as f64)).collect();
        let dense = robot.backbone_sigmas(10);
        Ok(Navigator { robot, spec, goal, goal_velocity: Vector3::zeros(), dt, psp, dense })
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Body coordinates of the points subjected to potentials.
    pub fn psp_sigmas(&self) -> &[f64] {
        &self.psp
    }

    /// Tendon rates `u` (3N, written into `out`) for the (estimated) state `q` among `obstacles`.
    pub fn command(&self, q: &[f64], obstacles: &Obstacles, out: &mut [f64]) -> Result<CommandInfo> {
        self.robot.check_q("q", q)?;
        let n3 = self.robot.n_tendons();
        if out.len() != n3 {
            return Err(invalid("out", format!("{n3} values"), out.len()));
        }
        let spec = &self.spec;
        let frames = self.robot.frames(q, true);
        let mut jac = vec![0.0; 3 * n3];
        let mut tmp = vec![0.0; n3];

        // Attraction at the end effector (eqs. 11.10-11.11).
        let n = self.robot.n_segments() as f64;
        let mut jac_e = vec![0.0; 3 * n3];
        let tip = self.robot.pose_jacobian_at(&frames, n, &mut jac_e);
        let ff = if spec.feedforward { self.goal_velocity } else { Vector3::zeros() };
        let v_goal = fields::attractive(&tip.p, &self.goal, &ff, spec.gain, spec.max_tip_speed);
        damped_pinv_apply(&jac_e, n3, &v_goal, spec.damping, out);

        // Contacts: for the field, the closest pair over all obstacles; for the safety filter,
        // the closest point to each obstacle on the continuous backbone.
        let mut contacts: Vec<Contact> = Vec::new();
        for g in 0..obstacles.groups() {
            contacts.push(closest_contact(&self.robot, &frames, obstacles, g, &self.dense, true));
        }
        let mut info = CommandInfo { v_goal, v_obs: Vector3::zeros(), contact: None, filtered: false };
        let pair = match spec.method {
            Method::None => None,
            Method::Electric => (0..obstacles.groups())
                .map(|g| closest_contact(&self.robot, &frames, obstacles, g, &self.psp, false))
                .min_by(|a, b| a.clearance.total_cmp(&b.clearance)),
            Method::Magnetic => contacts.iter().copied().min_by(|a, b| a.clearance.total_cmp(&b.clearance)),
        };
        if let Some(c) = pair {
            let pose = self.robot.pose_jacobian_at(&frames, c.sigma, &mut jac);
            let dir = c.surface - c.body;
            let dn = dir.norm();
            let toward = if dn > 1e-12 { dir / dn } else { pose.tangent() };
            let v_obs = match spec.method {
                Method::Electric => fields::electric(c.clearance, &(-toward), spec.eta, spec.rho0, spec.max_repulsive_speed),
                Method::Magnetic => {
                    // r_o: from the body surface to the obstacle surface.
                    let r_o = toward * c.clearance.max(fields::MIN_DISTANCE);
                    let prefer = self.goal - tip.p;
                    fields::saturate(
                        fields::magnetic(&r_o, &pose.tangent(), spec.c, spec.rb, spec.collinear_tol, &prefer),
                        spec.max_repulsive_speed,
                    )
                }
                Method::None => Vector3::zeros(),
            };
            if v_obs.norm() > 0.0 {
                damped_pinv_apply(&jac, n3, &v_obs, spec.damping, &mut tmp);
                if spec.priority == Priority::Nullspace {
                    // tmp <- (I - J_e^+ J_e) tmp
                    let mut je_u = Vector3::zeros();
                    for r in 0..3 {
                        je_u[r] = (0..n3).map(|k| jac_e[r * n3 + k] * tmp[k]).sum();
                    }
                    let mut back = vec![0.0; n3];
                    damped_pinv_apply(&jac_e, n3, &je_u, spec.damping, &mut back);
                    for (t, b) in tmp.iter_mut().zip(&back) {
                        *t -= b;
                    }
                }
                for (o, t) in out.iter_mut().zip(&tmp) {
                    *o += t;
                }
            }
            info.v_obs = v_obs;
            info.contact = Some(c);
        }

        // Safety filter: bound the approach speed of each obstacle's closest body point,
        // a_i . u <= b_i with a_i = J_i^T n_i. Cyclic projections onto the half-spaces until all
        // hold together (one projection per obstacle can undo another's).
        if spec.barrier_distance > 0.0 && spec.method != Method::None {
            let mut rows: Vec<(Vec<f64>, f64, f64)> = Vec::new();
            // A point cloud is one group but may hold several objects: guard every local
            // minimum of its clearance along the backbone, not only the global one.
            let mut guarded: Vec<(usize, Contact)> = contacts.iter().copied().enumerate().collect();
            if !obstacles.points.is_empty() {
                let g = obstacles.spheres.len();
                guarded.retain(|(k, _)| *k != g);
                let samples: Vec<Contact> = self.dense.iter().map(|&sg| contact_at(&self.robot, &frames, obstacles, g, sg)).collect();
                for k in 0..samples.len() {
                    let left = k == 0 || samples[k - 1].clearance >= samples[k].clearance;
                    let right = k + 1 == samples.len() || samples[k + 1].clearance > samples[k].clearance;
                    if left && right {
                        guarded.push((g, samples[k]));
                    }
                }
            }
            for &(g, ref c) in &guarded {
                // An obstacle closing in at speed v needs the filter that much earlier.
                let closing = obstacles.velocity(g);
                let spacing = if g >= obstacles.spheres.len() { obstacles.point_spacing(&c.surface) } else { 0.0 };
                // Between samples of spacing h the unseen surface can be up to h/sqrt(3) closer to
                // the body than the nearest sample (the circumcentre of a lattice triangle).
                let hidden = spacing / 3f64.sqrt();
                if c.clearance >= spec.barrier_distance + hidden + closing.norm() / spec.barrier_rate.max(1e-9) {
                    continue;
                }
                self.robot.pose_jacobian_at(&frames, c.sigma, &mut jac);
                // One half-space toward the closest surface point; for a point cloud, toward each
                // of the nearest samples, since the sampled surface between them is unseen.
                let targets: Vec<(Vector3<f64>, f64)> = if g >= obstacles.spheres.len() {
                    let rb = self.robot.radius_at(c.sigma);
                    obstacles.nearest_points(&c.body, 4).into_iter().map(|(d, p)| (p, d - rb)).collect()
                } else {
                    vec![(c.surface, c.clearance)]
                };
                for (surface, clearance) in targets {
                    let dir = surface - c.body;
                    if dir.norm() < 1e-12 {
                        continue;
                    }
                    let nrm = dir.normalize();
                    let a: Vec<f64> = (0..n3).map(|k| jac[k] * nrm[0] + jac[n3 + k] * nrm[1] + jac[2 * n3 + k] * nrm[2]).collect();
                    let aa: f64 = a.iter().map(|v| v * v).sum();
                    if aa > 1e-18 {
                        // d(clearance)/dt = n . v_obstacle - n . J u >= -rate (clearance - margin)
                        let margin = spec.barrier_margin + hidden;
                        let bound = spec.barrier_rate * (clearance - margin) + nrm.dot(&closing);
                        rows.push((a, bound, aa));
                    }
                }
            }
            // Start from the limited nominal command; project cyclically onto every barrier
            // half-space and the box of admissible rates (tendon rate and length limits), so
            // that the limits cannot undo the filter afterwards.
            limit_rates(&self.robot, q, self.dt, out);
            let bx = rate_box(&self.robot, q, self.dt);
            for _ in 0..200 {
                let mut worst: f64 = 0.0;
                for (a, bound, aa) in &rows {
                    let approach: f64 = a.iter().zip(out.iter()).map(|(a, u)| a * u).sum();
                    if approach > *bound {
                        worst = worst.max(approach - bound);
                        let k = (approach - bound) / aa;
                        for (o, a) in out.iter_mut().zip(a) {
                            *o -= k * a;
                        }
                        info.filtered = true;
                    }
                }
                for (o, (lo, hi)) in out.iter_mut().zip(&bx) {
                    *o = o.clamp(*lo, *hi);
                }
                if worst <= 1e-12 {
                    break;
                }
            }
            // Projections converge slowly when constraints are nearly opposed; u = 0 satisfies
            // every constraint with a non-negative bound and the box, so shrink toward it if a
            // constraint still fails.
            let mut scale: f64 = 1.0;
            for (a, bound, _) in &rows {
                let approach: f64 = a.iter().zip(out.iter()).map(|(a, u)| a * u).sum();
                if approach > *bound + 1e-12 && *bound >= 0.0 {
                    scale = scale.min(bound / approach);
                }
            }
            if scale < 1.0 {
                out.iter_mut().for_each(|v| *v *= scale);
            }
        }
        limit_rates(&self.robot, q, self.dt, out);
        if out.iter().any(|v| !v.is_finite()) {
            out.iter_mut().for_each(|v| *v = 0.0);
            return Err(crate::error::Error::Numerical("navigator command".into()));
        }
        Ok(info)
    }
}
