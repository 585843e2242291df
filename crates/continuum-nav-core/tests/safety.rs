//! The QP safety filter as a property: over random states, spheres and nominal commands, the
//! filtered command satisfies every barrier row and the rate/length box, and the true clearance
//! after the tick stays >= 0 when it started at or above the margin.

use continuum_nav_core::control::rate_box;
use continuum_nav_core::navigation::qp;
use continuum_nav_core::navigation::safety::{barriers, guarded_pairs};
use continuum_nav_core::obstacles::{closest_contacts, Obstacles, Sphere};
use continuum_nav_core::{NavigatorConfig, Robot};
use nalgebra::Vector3;
use proptest::prelude::*;

const DT: f64 = 0.01;

fn clearance(robot: &Robot, q: &[f64], obs: &Obstacles) -> f64 {
    let frames = robot.frames(q, false);
    closest_contacts(robot, &frames, obs, &robot.backbone_sigmas(40), true).iter().map(|c| c.clearance).fold(f64::INFINITY, f64::min)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]
    #[test]
    fn filtered_commands_keep_every_constraint_and_the_body_clear(
        q in prop::collection::vec(-0.009f64..0.009, 9),
        u_nom in prop::collection::vec(-0.05f64..0.05, 9),
        sigma in 0.5f64..3.0,
        side in prop::collection::vec(-1.0f64..1.0, 3),
        gap in 0.0045f64..0.03,
        radius in 0.005f64..0.03,
        speed in 0.0f64..0.01,
    ) {
        let robot = Robot::default_robot();
        let cfg = NavigatorConfig::default();
        let frames = robot.frames(&q, true);
        // A sphere beside the body point at sigma, `gap` from its surface, drifting toward it.
        let p = robot.position_at(&frames, sigma);
        let t = robot.pose_at(&frames, sigma).tangent();
        let s = Vector3::new(side[0], side[1], side[2]);
        let n = s - t * t.dot(&s);
        prop_assume!(n.norm() > 0.1);
        let n = n.normalize();
        let mut sphere = Sphere::new(p + n * (robot.radius_at(sigma) + gap + radius), radius);
        sphere.velocity = -n * speed;
        let obs = Obstacles { spheres: vec![sphere], points: Default::default() };
        let before = clearance(&robot, &q, &obs);
        prop_assume!(before >= cfg.barrier_margin);

        let dense = robot.backbone_sigmas(10);
        let contacts = closest_contacts(&robot, &frames, &obs, &dense, true);
        let rows = barriers(&robot, &frames, &obs, &cfg, &guarded_pairs(&robot, &frames, &obs, &dense, &contacts, cfg.barrier_margin));
        let bx = rate_box(&robot, &q, DT);
        let mut u = u_nom.clone();
        let out = qp::filter(&mut u, &rows, &bx);
        prop_assert!(!out.failed);
        prop_assert!(!out.infeasible, "u = 0 holds every row here, so the program is feasible");
        for r in &rows {
            let approach: f64 = r.a.iter().zip(&u).map(|(a, u)| a * u).sum();
            prop_assert!(approach <= r.bound + 1e-7 * r.aa.sqrt(), "row violated: {} > {}", approach, r.bound);
        }
        for (v, (lo, hi)) in u.iter().zip(&bx) {
            prop_assert!(*v >= *lo && *v <= *hi);
        }
        // One tick of the plant with the obstacle moving on: the body stays clear.
        let q1: Vec<f64> = q.iter().zip(&u).map(|(q, u)| q + DT * u).collect();
        let mut moved = obs.clone();
        let v = moved.spheres[0].velocity;
        moved.spheres[0].center += v * DT;
        let after = clearance(&robot, &q1, &moved);
        prop_assert!(after >= 0.0, "clearance {} -> {}", before, after);
    }
}
