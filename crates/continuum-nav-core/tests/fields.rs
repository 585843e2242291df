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
