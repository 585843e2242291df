//! The point-cloud index against the linear scan: over random clouds (with duplicates and lattice
//! ties) the indexed queries return the same points and distances, the navigator's whole command
//! (closest points, every clearance minimum, the safety rows, the QP) is bit-identical, and
//! voxel down-sampling moves the distance to the cloud by no more than its stated bound.

use continuum_nav_core::cloud::{brute_nearest, brute_nearest_k, PointCloud};
use continuum_nav_core::navigation::safety::{barriers, guarded_pairs};
use continuum_nav_core::obstacles::{closest_contacts, Obstacles};
use continuum_nav_core::{Navigator, NavigatorConfig, Robot};
use nalgebra::Vector3;
use proptest::prelude::*;

/// A random cloud of `n` points in a 10 cm box; with `lattice`, coordinates on a 5 mm grid (many
/// exact ties) and every fifth point duplicated.
fn cloud(seed: u64, n: usize, lattice: bool) -> Vec<Vector3<f64>> {
    let mut s = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut u = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        (s >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut pts = Vec::with_capacity(n);
    while pts.len() < n {
        let mut p = Vector3::new(u() - 0.5, u() - 0.5, u() * 0.5 + 0.05) * 0.2;
        if lattice {
            p = p.map(|v| (v / 0.005).round() * 0.005);
            if pts.len() % 5 == 4 {
                pts.push(pts[pts.len() - 1]);
                continue;
            }
        }
        pts.push(p);
    }
    pts
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn indexed_queries_equal_the_scan(seed in 0u64..1_000_000, n in 64usize..3000, lattice in any::<bool>(), q in prop::collection::vec(-0.12f64..0.12, 3), k in 1usize..9) {
        let pts = cloud(seed, n, lattice);
        let c = PointCloud::new(pts.clone());
        prop_assert!(c.indexed());
        let mut x = Vector3::new(q[0], q[1], q[2] + 0.1);
        if lattice {
            // On the lattice's cell centres and faces: equidistant neighbours.
            x = x.map(|v| (v / 0.0025).round() * 0.0025);
        }
        prop_assert_eq!(c.nearest(&x), brute_nearest(&pts, &x));
        prop_assert_eq!(c.nearest_k(&x, k), brute_nearest_k(&pts, &x, k));
        prop_assert_eq!(c.spacing(&x), PointCloud::unindexed(pts.clone()).spacing(&x));
    }

    #[test]
    fn navigator_commands_are_bit_identical_with_and_without_the_index(seed in 0u64..1_000_000, n in 64usize..2000, lattice in any::<bool>(), q in prop::collection::vec(-0.008f64..0.008, 9)) {
        let robot = Robot::default_robot();
        // The cloud around the body: shifted so that it is within the barrier distance.
        let pts: Vec<Vector3<f64>> = cloud(seed, n, lattice).into_iter().map(|p| p + Vector3::new(0.03, 0.0, 0.0)).collect();
        let indexed = Obstacles { spheres: vec![], points: PointCloud::new(pts.clone()) };
        let scanned = Obstacles { spheres: vec![], points: PointCloud::unindexed(pts) };
        let frames = robot.frames(&q, true);
        let dense = robot.backbone_sigmas(10);
        let ci = closest_contacts(&robot, &frames, &indexed, &dense, true);
        let cs = closest_contacts(&robot, &frames, &scanned, &dense, true);
        prop_assert_eq!(&ci, &cs);
        let cfg = NavigatorConfig::default();
        let ri = barriers(&robot, &frames, &indexed, &cfg, &guarded_pairs(&robot, &frames, &indexed, &dense, &ci, cfg.barrier_margin));
        let rs = barriers(&robot, &frames, &scanned, &cfg, &guarded_pairs(&robot, &frames, &scanned, &dense, &cs, cfg.barrier_margin));
        prop_assert_eq!(ri, rs);
        let goal = robot.pose(&[0.004, -0.002, -0.002, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0], 3.0).unwrap().p;
        let mut a = Navigator::new(robot.clone(), cfg.clone(), goal, 0.01).unwrap();
        let mut b = Navigator::new(robot.clone(), cfg, goal, 0.01).unwrap();
        let (mut ua, mut ub) = (vec![0.0; 9], vec![0.0; 9]);
        let ia = a.command(&q, &indexed, &mut ua).unwrap();
        let ib = b.command(&q, &scanned, &mut ub).unwrap();
        prop_assert_eq!(ia, ib);
        prop_assert_eq!(ua.iter().map(|v| v.to_bits()).collect::<Vec<_>>(), ub.iter().map(|v| v.to_bits()).collect::<Vec<_>>());
    }

    #[test]
    fn voxel_downsampling_moves_the_distance_by_at_most_half_a_voxel_diagonal(seed in 0u64..1_000_000, n in 100usize..3000, voxel in 0.001f64..0.02, q in prop::collection::vec(-0.15f64..0.15, 3)) {
        let pts = cloud(seed, n, false);
        let down = PointCloud::downsampled(pts.clone(), voxel).unwrap();
        prop_assert!(down.len() <= pts.len());
        let bound = 0.5 * 3f64.sqrt() * voxel;
        prop_assert_eq!(down.distance_error(), bound);
        let x = Vector3::new(q[0], q[1], q[2] + 0.1);
        let exact = brute_nearest(&pts, &x).0;
        let approx = down.nearest(&x).0;
        prop_assert!((approx - exact).abs() <= bound * (1.0 + 1e-12), "{} vs {} (bound {})", approx, exact, bound);
        // Every original point is within the bound of a kept one.
        for p in pts.iter().step_by(17) {
            prop_assert!(down.nearest(p).0 <= bound * (1.0 + 1e-12));
        }
    }
}

#[test]
fn the_bound_is_nearly_attained_so_it_is_not_loose() {
    // A point at a voxel's corner is half a diagonal from the centre that replaces it.
    let h = 0.01;
    let down = PointCloud::downsampled(vec![Vector3::new(1e-12, 1e-12, 1e-12)], h).unwrap();
    let d = down.nearest(&Vector3::zeros()).0;
    assert!((d - down.distance_error()).abs() < 1e-9, "{d} vs {}", down.distance_error());
}

#[test]
fn the_safety_rows_widen_their_margin_by_the_downsampling_bound() {
    let robot = Robot::default_robot();
    let q = [0.0; 9];
    let frames = robot.frames(&q, true);
    let dense = robot.backbone_sigmas(10);
    let pts: Vec<Vector3<f64>> = cloud(7, 500, false).into_iter().map(|p| p + Vector3::new(0.03, 0.0, 0.0)).collect();
    let error = 0.002;
    let plain = Obstacles { spheres: vec![], points: PointCloud::new(pts.clone()) };
    let coarse = Obstacles { spheres: vec![], points: PointCloud::with_error(pts, error) };
    let cfg = NavigatorConfig::default();
    let rows = |o: &Obstacles| {
        let c = closest_contacts(&robot, &frames, o, &dense, true);
        barriers(&robot, &frames, o, &cfg, &guarded_pairs(&robot, &frames, o, &dense, &c, cfg.barrier_margin))
    };
    let (a, b) = (rows(&plain), rows(&coarse));
    assert!(!a.is_empty() && a.len() <= b.len());
    // The rows of the plain cloud reappear with their bound lowered by rate * error.
    for r in &a {
        let twin = b.iter().find(|s| s.a == r.a).expect("same row");
        assert!((r.bound - twin.bound - cfg.barrier_rate * error).abs() < 1e-12, "{} vs {}", r.bound, twin.bound);
    }
}
