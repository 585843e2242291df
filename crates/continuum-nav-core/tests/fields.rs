//! Lemmas 2 and 3 of the chapter as properties, and the collinear special case.

use continuum_nav_core::fields::{electric, magnetic};
use nalgebra::Vector3;
use proptest::prelude::*;

fn unit(v: [f64; 3]) -> Option<Vector3<f64>> {
    let v = Vector3::from(v);
    (v.norm() > 1e-3).then(|| v.normalize())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    #[test]
    fn lemma2_force_never_attracts(l in prop::array::uniform3(-1.0f64..1.0), r in prop::array::uniform3(-0.04f64..0.04), tol in 0.0f64..0.2) {
        if let Some(l) = unit(l) {
            let r = Vector3::from(r);
            let f = magnetic(&r, &l, 1.0, 0.05, tol, &Vector3::new(0.3, -0.2, 0.1));
            prop_assert!(f.dot(&r) <= 1e-12 * f.norm() * r.norm());
        }
    }

    #[test]
    fn lemma3_no_component_along_the_backbone(l in prop::array::uniform3(-1.0f64..1.0), r in prop::array::uniform3(-0.04f64..0.04), tol in 0.0f64..0.2) {
        if let Some(l) = unit(l) {
            let f = magnetic(&Vector3::from(r), &l, 1.0, 0.05, tol, &Vector3::x());
            prop_assert!(l.dot(&f).abs() <= 1e-12 * f.norm().max(1e-300));
        }
    }

    #[test]
    fn collinear_case_pushes_sideways(l in prop::array::uniform3(-1.0f64..1.0), d in 0.002f64..0.04, sign in prop_oneof![Just(1.0), Just(-1.0)]) {
        if let Some(l) = unit(l) {
            let r = l * (d * sign);
            let plain = magnetic(&r, &l, 1.0, 0.05, 0.0, &Vector3::x());
            prop_assert!(plain.norm() < 1e-9 * (1.0 / (d * d)));
            let f = magnetic(&r, &l, 1.0, 0.05, 0.02, &Vector3::new(0.1, 0.7, -0.2));
            prop_assert!(f.norm() > 0.0);
            prop_assert!(l.dot(&f).abs() < 1e-9 * f.norm());
        }
    }

    #[test]
    fn electric_pushes_away(rho in 1e-4f64..0.05, a in prop::array::uniform3(-1.0f64..1.0)) {
        if let Some(a) = unit(a) {
            let v = electric(rho, &a, 1e-6, 0.04, f64::INFINITY);
            prop_assert!(v.dot(&a) >= 0.0);
            prop_assert!(v.cross(&a).norm() <= 1e-12 * v.norm().max(1e-300));
            if rho >= 0.04 { prop_assert_eq!(v.norm(), 0.0); }
        }
    }
}

/// A unit vector at angle asin(s) from `l`, in the plane of `l` and `side` (side not along l).
fn at_sine(l: &Vector3<f64>, side: &Vector3<f64>, s: f64, forward: f64) -> Vector3<f64> {
    let n = (side - l * l.dot(side)).normalize();
    l * (forward * (1.0 - s * s).sqrt()) + n * s
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1000))]

    /// The blend of the plain and the 90-degree expressions leaves no jump at the threshold: on
    /// either side of sin = tol the force is the same to the size of the step.
    #[test]
    fn collinear_blend_is_continuous_at_the_threshold(
        l in prop::array::uniform3(-1.0f64..1.0),
        side in prop::array::uniform3(-1.0f64..1.0),
        d in 0.002f64..0.039,
        tol in 0.001f64..0.2,
        forward in prop_oneof![Just(1.0), Just(-1.0)],
    ) {
        if let (Some(l), Some(side)) = (unit(l), unit(side)) {
            prop_assume!(l.cross(&side).norm() > 1e-2);
            let below = at_sine(&l, &side, tol * (1.0 - 1e-9), forward) * d;
            let above = at_sine(&l, &side, tol * (1.0 + 1e-9), forward) * d;
            let f_below = magnetic(&below, &l, 1.0, 0.04, tol, &Vector3::x());
            let f_above = magnetic(&above, &l, 1.0, 0.04, tol, &Vector3::x());
            prop_assert!(f_above.norm() > 0.0);
            prop_assert!((f_above - f_below).norm() <= 1e-7 * f_above.norm(), "{} vs {}", f_below.norm(), f_above.norm());
            // and just below the threshold still Lemmas 2 and 3
            prop_assert!(f_below.dot(&below) <= 0.0);
            prop_assert!(l.dot(&f_below).abs() <= 1e-12 * f_below.norm());
        }
    }

    /// Inside the blend |F| moves monotonically from the 90-degree value |cos| c f |r| (s = 0)
    /// to the plain one: no spike, no dip below both.
    #[test]
    fn collinear_blend_stays_between_the_two_expressions(
        l in prop::array::uniform3(-1.0f64..1.0),
        side in prop::array::uniform3(-1.0f64..1.0),
        d in 0.002f64..0.039,
        x in 0.0f64..1.0,
    ) {
        if let (Some(l), Some(side)) = (unit(l), unit(side)) {
            prop_assume!(l.cross(&side).norm() > 1e-2);
            let tol = 0.05;
            let s = x * tol;
            let r = at_sine(&l, &side, s, 1.0) * d;
            let f = magnetic(&r, &l, 1.0, 0.04, tol, &Vector3::x()).norm();
            let k = continuum_nav_core::fields::magnetic_influence(d, 0.04) * d;
            let (plain, right_angle) = (k * s, k * (1.0 - s * s).sqrt());
            prop_assert!(f <= right_angle * (1.0 + 1e-12) && f >= plain * (1.0 - 1e-12), "{plain} <= {f} <= {right_angle}");
        }
    }
}

mod penetration {
    use continuum_nav_core::navigation::{Method, Navigator, NavigatorConfig, Profile};
    use continuum_nav_core::obstacles::{Obstacles, Sphere};
    use continuum_nav_core::Robot;
    use nalgebra::Vector3;
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// Deep-penetration rule: with a backbone point inside a sphere, both methods' repulsion
        /// (both profiles) points out of it, and the published command (repulsion alone, no
        /// safety filter) moves the contributing body point away from the centre. The project
        /// profile's safety filter (navigation/safety.rs) builds its barrier on the surface
        /// direction, which still flips inside a sphere; it is not checked here.
        #[test]
        fn repulsion_points_out_of_a_penetrated_sphere(
            q in prop::collection::vec(-0.008f64..0.008, 9),
            sigma in 0.3f64..2.7,
            offset in prop::array::uniform3(-1.0f64..1.0),
            depth in 0.05f64..0.8,
            radius in 0.015f64..0.04,
            method in prop_oneof![Just(Method::Electric), Just(Method::Magnetic)],
            profile in prop_oneof![Just(Profile::Project), Just(Profile::Published)],
        ) {
            let offset = Vector3::from(offset);
            prop_assume!(offset.norm() > 1e-3);
            let robot = Robot::uniform(3, 0.1, 0.01, 0.012).unwrap();
            let body = robot.pose(&q, sigma).unwrap().p;
            let center = body + offset.normalize() * (depth * radius);
            let obs = Obstacles { spheres: vec![Sphere::new(center, radius)], points: Default::default() };
            let tip = robot.pose(&q, 3.0).unwrap().p;
            let cfg = NavigatorConfig { method, profile, ..Default::default() };
            let mut nav = Navigator::new(robot.clone(), cfg, tip, 0.001).unwrap();
            let mut u = vec![0.0; 9];
            let info = nav.command(&q, &obs, &mut u).unwrap();
            let c = info.contact.expect("a contributing pair");
            let inside = (c.body - center).norm() < radius;
            prop_assume!(inside);
            let out = (c.body - center).normalize();
            // The repulsive velocity has a part out of the sphere (the magnetic one is normal to
            // the backbone, so only its projection), and the body point really moves out.
            prop_assert!(info.v_obs.dot(&out) > 0.0, "{:?}: v_obs {:?} out {:?}", method, info.v_obs, out);
            if profile != Profile::Published {
                return Ok(());
            }
            let jac = robot.jacobian(&q, c.sigma).unwrap();
            let v = Vector3::from_fn(|r, _| (0..9).map(|k| jac[r * 9 + k] * u[k]).sum());
            prop_assert!(v.dot(&out) > 0.0, "{:?} {:?}: body velocity {:?}", method, profile, v);
        }
    }
}
