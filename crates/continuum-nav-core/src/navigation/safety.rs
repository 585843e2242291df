//! The safety filter (beyond the chapter): one approach-speed half-space per guarded
//! body/obstacle pair, `a . u <= b` with `a = J^T n`, enforced together with the box of
//! admissible tendon rates (rate and length limits).
//!
//! The barrier: `d(clearance)/dt = n . v_obstacle - n . J u >= -rate (clearance - margin)`, so the
//! closest body point approaches no faster than the clearance above the margin allows.

use nalgebra::Vector3;

use super::NavigatorConfig;
use crate::control::{limit_rates, rate_box};
use crate::kinematics::{Frames, Robot};
use crate::obstacles::{contact_at, Contact, Obstacles};

/// One half-space `a . u <= bound` (`aa = |a|^2`).
#[derive(Debug, Clone, PartialEq)]
pub struct Barrier {
    pub a: Vec<f64>,
    pub bound: f64,
    pub aa: f64,
}

/// The body/obstacle pairs the filter guards: the closest backbone point to each sphere, and for
/// a point cloud (one group that may hold several objects) every local minimum of its clearance
/// along the backbone, not only the global one, and every sampled body point inside `margin` \[m\]
/// plus the unseen-surface bound there.
pub fn guarded_pairs(robot: &Robot, frames: &Frames, obstacles: &Obstacles, dense: &[f64], contacts: &[Contact], margin: f64) -> Vec<(usize, Contact)> {
    guarded_pairs_with(robot, frames, obstacles, dense, contacts, false, margin)
}

/// [`guarded_pairs`], and with `every_minimum` also every further local minimum of each sphere's
/// clearance along the backbone (a body curled round a large sphere approaches it at two places;
/// guarding only the closest lets the other one close in while the rows swap between them).
///
/// Why a cloud's in-margin samples are guarded, not only its minima: two body points inside the
/// margin of one sampled surface take turns being the minimum; the one that is not gets no row
/// on that tick and the unfiltered command drives it back in, so it chatters into the surface
/// (random-clouds-4242-0007 without the escape planner ended 0.40 mm inside before this).
pub fn guarded_pairs_with(
    robot: &Robot,
    frames: &Frames,
    obstacles: &Obstacles,
    dense: &[f64],
    contacts: &[Contact],
    every_minimum: bool,
    margin: f64,
) -> Vec<(usize, Contact)> {
    let mut guarded: Vec<(usize, Contact)> = contacts.iter().copied().enumerate().collect();
    // The local minima of group g's sampled clearance, and with `within` also every sample whose
    // clearance is below it plus the unseen-surface bound there.
    let local_minima = |g: usize, within: Option<f64>| -> Vec<Contact> {
        let samples: Vec<Contact> = dense.iter().map(|&sg| contact_at(robot, frames, obstacles, g, sg)).collect();
        (0..samples.len())
            .filter(|&k| {
                let left = k == 0 || samples[k - 1].clearance >= samples[k].clearance;
                let right = k + 1 == samples.len() || samples[k + 1].clearance > samples[k].clearance;
                let inside = within.is_some_and(|m| samples[k].clearance < m + hidden_surface(obstacles, g, &samples[k]));
                left && right || inside
            })
            .map(|k| samples[k])
            .collect()
    };
    if every_minimum {
        for (g, closest) in contacts.iter().enumerate().take(obstacles.spheres.len()) {
            // The global minimum is guarded already (refined); add the others, away from it.
            for c in local_minima(g, None) {
                if (c.sigma - closest.sigma).abs() > 1.5 * (dense[1] - dense[0]) {
                    guarded.push((g, c));
                }
            }
        }
    }
    if !obstacles.points.is_empty() {
        let g = obstacles.spheres.len();
        guarded.retain(|(k, _)| *k != g);
        guarded.extend(local_minima(g, Some(margin)).into_iter().map(|c| (g, c)));
    }
    guarded
}

/// The barrier half-spaces of the guarded pairs that are close enough to matter.
pub fn barriers(robot: &Robot, frames: &Frames, obstacles: &Obstacles, cfg: &NavigatorConfig, guarded: &[(usize, Contact)]) -> Vec<Barrier> {
    barriers_counted(robot, frames, obstacles, cfg, guarded).0
}

/// How much closer than the contact `c` with obstacle group `g` the unseen surface may be \[m\]:
/// 0 for a sphere; for the point cloud, [`crate::cloud::PointCloud::unseen_surface`] at the
/// contact. The rows keep the margin plus this; so do the escape planner's states.
pub fn hidden_surface(obstacles: &Obstacles, g: usize, c: &Contact) -> f64 {
    if g < obstacles.spheres.len() {
        return 0.0;
    }
    obstacles.points.unseen_surface(&c.surface)
}

/// [`barriers`], and the number of rows that could not be written because the body point cannot
/// move along their normal (at the base: `J^T n = 0`) while they ask it to retreat (negative
/// bound): rows that cannot be met, which the navigator reports as infeasible, never drops silently.
pub fn barriers_counted(robot: &Robot, frames: &Frames, obstacles: &Obstacles, cfg: &NavigatorConfig, guarded: &[(usize, Contact)]) -> (Vec<Barrier>, usize) {
    let mut unmet = 0;
    let n3 = robot.n_tendons();
    let mut jac = vec![0.0; 3 * n3];
    let mut rows = Vec::new();
    for &(g, ref c) in guarded {
        // An obstacle closing in at speed v needs the filter that much earlier.
        let closing = obstacles.velocity(g);
        // Robust rows (input-to-state safe form): the sphere's velocity may be off by this much
        // along the normal, and the row takes the worst case, so the error does not accumulate
        // into the clearance over the run (it would settle at err / barrier_rate below the margin).
        let closing_error = obstacles.speed_uncertainty(g);
        let is_cloud = g >= obstacles.spheres.len();
        // A map's cloud carries per-point motion (camera map): the fastest of the nearest
        // points decides how early the rows start; each row then takes its own point's closing
        // speed. A static
        // cloud (no motion) gives 0 here and the rows are what they were.
        let moving = if is_cloud && !obstacles.points.motion().is_empty() { obstacles.points.nearest_k_moving(&c.body, 4) } else { Vec::new() };
        let cloud_speed = moving.iter().map(|(_, _, m)| m.velocity.norm() + m.uncertainty).fold(0.0, f64::max);
        let hidden = hidden_surface(obstacles, g, c);
        if c.clearance >= cfg.barrier_distance + hidden + (closing.norm() + closing_error + cloud_speed) / cfg.barrier_rate.max(1e-9) {
            continue;
        }
        robot.pose_jacobian_at(frames, c.sigma, &mut jac);
        // One half-space toward the closest surface point; for a point cloud, toward each of the
        // nearest samples, since the sampled surface between them is unseen.
        let targets: Vec<(Vector3<f64>, f64, Option<crate::cloud::PointMotion>)> = if is_cloud {
            let rb = robot.radius_at(c.sigma);
            if moving.is_empty() {
                obstacles.nearest_points(&c.body, 4).into_iter().map(|(d, p)| (p, d - rb, None)).collect()
            } else {
                moving.into_iter().map(|(d, p, m)| (p, d - rb, Some(m))).collect()
            }
        } else {
            vec![(c.surface, c.clearance, None)]
        };
        // A backbone point inside a sphere (deep penetration) has the nearest surface point
        // outward: approaching the obstacle then means moving away from that point.
        let inside = !is_cloud && obstacles.surface_distance(g, &c.body).0 < 0.0;
        for (surface, clearance, motion) in targets {
            let dir = surface - c.body;
            if dir.norm() < 1e-12 {
                continue;
            }
            let nrm = if inside { -dir.normalize() } else { dir.normalize() };
            let a: Vec<f64> = (0..n3).map(|k| jac[k] * nrm[0] + jac[n3 + k] * nrm[1] + jac[2 * n3 + k] * nrm[2]).collect();
            let aa: f64 = a.iter().map(|v| v * v).sum();
            let margin = cfg.barrier_margin + hidden;
            let mut bound = cfg.barrier_rate * (clearance - margin) + nrm.dot(&closing) - closing_error;
            if let Some(m) = motion {
                // Worst case: the point closes in at its estimate plus its uncertainty.
                bound += nrm.dot(&m.velocity) - m.uncertainty;
            }
            if aa > 1e-18 {
                rows.push(Barrier { a, bound, aa });
            } else if bound < 0.0 {
                unmet += 1;
            }
        }
    }
    (rows, unmet)
}

/// Enforces `rows` and the rate box on `out` (3N): starts from the limited nominal command and
/// projects cyclically onto every half-space and the box, so that the limits cannot undo the
/// filter afterwards; returns whether the command changed.
pub fn enforce(robot: &Robot, q: &[f64], dt: f64, rows: &[Barrier], out: &mut [f64]) -> bool {
    let mut filtered = false;
    limit_rates(robot, q, dt, out);
    let bx = rate_box(robot, q, dt);
    for _ in 0..200 {
        let mut worst: f64 = 0.0;
        for r in rows {
            let approach: f64 = r.a.iter().zip(out.iter()).map(|(a, u)| a * u).sum();
            if approach > r.bound {
                worst = worst.max(approach - r.bound);
                let k = (approach - r.bound) / r.aa;
                for (o, a) in out.iter_mut().zip(&r.a) {
                    *o -= k * a;
                }
                filtered = true;
            }
        }
        for (o, (lo, hi)) in out.iter_mut().zip(&bx) {
            *o = o.clamp(*lo, *hi);
        }
        if worst <= 1e-12 {
            break;
        }
    }
    // Projections converge slowly when constraints are nearly opposed; u = 0 satisfies every
    // constraint with a non-negative bound and the box, so shrink toward it if one still fails.
    let mut scale: f64 = 1.0;
    for r in rows {
        let approach: f64 = r.a.iter().zip(out.iter()).map(|(a, u)| a * u).sum();
        if approach > r.bound + 1e-12 && r.bound >= 0.0 {
            scale = scale.min(r.bound / approach);
        }
    }
    if scale < 1.0 {
        out.iter_mut().for_each(|v| *v *= scale);
    }
    filtered
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::{closest_contact, Sphere};

    fn setup(center: Vector3<f64>, radius: f64) -> (Robot, Vec<f64>, Obstacles, NavigatorConfig) {
        let robot = Robot::uniform(3, 0.1, 0.01, 0.012).unwrap();
        let q = vec![-0.004, 0.002, 0.002, 0.001, -0.0005, -0.0005, 0.0, 0.0, 0.0];
        let obs = Obstacles { spheres: vec![Sphere::new(center, radius)], points: Default::default() };
        (robot, q, obs, NavigatorConfig::default())
    }

    #[test]
    fn filtered_command_satisfies_every_barrier_and_the_box() {
        let (robot, q, obs, cfg) = setup(Vector3::new(0.03, 0.0, 0.2), 0.01);
        let frames = robot.frames(&q, true);
        let dense = robot.backbone_sigmas(10);
        let contacts = vec![closest_contact(&robot, &frames, &obs, 0, &dense, true)];
        let guarded = guarded_pairs(&robot, &frames, &obs, &dense, &contacts, cfg.barrier_margin);
        let rows = barriers(&robot, &frames, &obs, &cfg, &guarded);
        assert!(!rows.is_empty(), "the sphere is within the barrier distance");
        // A command that drives the closest body point straight at the sphere.
        let mut u: Vec<f64> = rows[0].a.iter().map(|a| 10.0 * a / rows[0].aa.sqrt()).collect();
        let before: f64 = rows[0].a.iter().zip(&u).map(|(a, u)| a * u).sum();
        assert!(before > rows[0].bound);
        assert!(enforce(&robot, &q, 0.01, &rows, &mut u));
        for r in &rows {
            let approach: f64 = r.a.iter().zip(&u).map(|(a, u)| a * u).sum();
            assert!(approach <= r.bound + 1e-9, "{approach} > {}", r.bound);
        }
        for (v, (lo, hi)) in u.iter().zip(rate_box(&robot, &q, 0.01)) {
            assert!(*v >= lo - 1e-15 && *v <= hi + 1e-15);
        }
    }

    #[test]
    fn inside_a_sphere_the_barrier_lets_the_body_out_and_not_further_in() {
        // The backbone point at sigma 1.5 of the straight robot, 5 mm inside a sphere.
        let (robot, _, _, cfg) = setup(Vector3::zeros(), 0.01);
        let q = vec![0.0; 9];
        let obs = Obstacles { spheres: vec![Sphere::new(Vector3::new(0.005, 0.0, 0.15), 0.01)], points: Default::default() };
        let frames = robot.frames(&q, true);
        let dense = robot.backbone_sigmas(10);
        let contacts = vec![closest_contact(&robot, &frames, &obs, 0, &dense, true)];
        let rows = barriers(&robot, &frames, &obs, &cfg, &guarded_pairs(&robot, &frames, &obs, &dense, &contacts, cfg.barrier_margin));
        assert!(!rows.is_empty());
        // Bending away from the sphere (toward -x: lengthen tendon 0 of segment 1) must be allowed
        // by every row, bending toward it (+x) must not.
        let away = vec![0.004, -0.002, -0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let toward: Vec<f64> = away.iter().map(|v| -v).collect();
        let dot = |a: &[f64], u: &[f64]| a.iter().zip(u).map(|(a, u)| a * u).sum::<f64>();
        assert!(rows.iter().all(|r| dot(&r.a, &away) < 0.0), "moving out must reduce the approach");
        assert!(rows.iter().any(|r| dot(&r.a, &toward) > r.bound), "moving in must violate a barrier");
    }

    #[test]
    fn far_obstacles_add_no_barrier() {
        let (robot, q, obs, cfg) = setup(Vector3::new(0.3, 0.0, 0.2), 0.01);
        let frames = robot.frames(&q, true);
        let dense = robot.backbone_sigmas(10);
        let contacts = vec![closest_contact(&robot, &frames, &obs, 0, &dense, true)];
        let rows = barriers(&robot, &frames, &obs, &cfg, &guarded_pairs(&robot, &frames, &obs, &dense, &contacts, cfg.barrier_margin));
        assert!(rows.is_empty());
        let mut u = vec![0.001; 9];
        assert!(!enforce(&robot, &q, 0.01, &rows, &mut u));
        assert_eq!(u, vec![0.001; 9]);
    }

    #[test]
    fn every_cloud_sample_inside_the_margin_is_guarded_not_only_the_minimum() {
        // A straight robot beside a line of points whose gap to the body grows from 0.5 to 3 mm
        // along z in [0.15, 0.25] m: the sampled clearance is monotone there, so it has one local
        // minimum, while several samples are inside the margin plus the unseen bound.
        let robot = Robot::uniform(3, 0.1, 0.01, 0.012).unwrap();
        let q = vec![0.0; 9];
        let frames = robot.frames(&q, true);
        let dense = robot.backbone_sigmas(10);
        let pts: Vec<Vector3<f64>> = (0..=100)
            .map(|k| {
                let z = 0.15 + 0.001 * k as f64;
                Vector3::new(0.012 + 0.0005 + 0.025 * (z - 0.15), 0.0, z)
            })
            .collect();
        let obs = Obstacles { spheres: vec![], points: crate::cloud::PointCloud::new(pts) };
        let cfg = NavigatorConfig::default();
        let contacts = crate::obstacles::closest_contacts(&robot, &frames, &obs, &dense, true);
        let minima_only = guarded_pairs(&robot, &frames, &obs, &dense, &contacts, f64::NEG_INFINITY);
        assert_eq!(minima_only.len(), 1, "one local minimum of a monotone clearance");
        let guarded = guarded_pairs(&robot, &frames, &obs, &dense, &contacts, cfg.barrier_margin);
        let inside: Vec<f64> = dense
            .iter()
            .map(|&sg| contact_at(&robot, &frames, &obs, 0, sg))
            .filter(|c| c.clearance < cfg.barrier_margin + hidden_surface(&obs, 0, c))
            .map(|c| c.sigma)
            .collect();
        assert!(inside.len() >= 3, "the scene puts several samples inside the margin: {inside:?}");
        for sg in &inside {
            assert!(guarded.iter().any(|(_, c)| (c.sigma - sg).abs() < 1e-12), "sample at sigma {sg} has no row");
        }
        // And they all get rows pushing them out (a bound below zero: inside the margin).
        let rows = barriers(&robot, &frames, &obs, &cfg, &guarded);
        assert!(rows.len() >= 4 * inside.len(), "{} rows for {} samples", rows.len(), inside.len());
    }
}
