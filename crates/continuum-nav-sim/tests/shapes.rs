//! Boxes, capsules and planes: signed distances against closed forms and brute-force surface sampling, ray
//! casts against the signed distance (a march along the ray), the body clearance metric in a
//! closed-loop run, what the camera sees of them, and validation errors that name the key.

use continuum_nav_core::Robot;
use continuum_nav_sim::camera::{CameraSpec, DepthCamera};
use continuum_nav_sim::shapes::{shapes_clearance, BoxSpec, CapsuleSpec, PlaneSpec, Shape};
use continuum_nav_sim::{run, RunOptions, Scenario};
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn a_box() -> Shape {
    Shape::from(&BoxSpec { center: [0.1, -0.02, 0.15], half_extents: [0.03, 0.01, 0.05], yaw: 0.6 })
}

/// Distance from `x` to the box surface as the least distance to each of its six faces (the
/// nearest point of a face is the clamped projection), a route other than the signed-distance
/// formula.
fn box_surface_distance(x: &Vector3<f64>, center: Vector3<f64>, yaw: f64, h: [f64; 3]) -> f64 {
    let (s, c) = yaw.sin_cos();
    let local = Vector3::new(c * (x - center).x + s * (x - center).y, -s * (x - center).x + c * (x - center).y, (x - center).z);
    let mut best = f64::INFINITY;
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for sign in [-1.0, 1.0] {
            // The face's closest point is the clamp of the projection: exact on each face.
            let mut p = local;
            p[axis] = sign * h[axis];
            p[u] = p[u].clamp(-h[u], h[u]);
            p[v] = p[v].clamp(-h[v], h[v]);
            best = best.min((local - p).norm());
        }
    }
    best
}

fn a_capsule() -> Shape {
    Shape::from(&CapsuleSpec { a: [0.08, -0.05, 0.1], b: [0.12, 0.01, 0.2], radius: 0.015 })
}

#[test]
fn capsule_signed_distance_is_the_distance_to_densely_sampled_axis_points_minus_the_radius() {
    let c = a_capsule();
    let (a, b) = (Vector3::new(0.08, -0.05, 0.1), Vector3::new(0.12, 0.01, 0.2));
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..300 {
        let x = Vector3::new(rng.random_range(0.0..0.2), rng.random_range(-0.1..0.06), rng.random_range(0.05..0.25));
        // 20001 points of the axis: the least distance to them is within half a spacing of exact
        let brute = (0..=20_000).map(|k| (x - (a + (b - a) * (k as f64 / 20_000.0))).norm()).fold(f64::INFINITY, f64::min) - 0.015;
        let sd = c.signed_distance(&x);
        assert!(sd <= brute + 1e-15 && brute - sd < 1e-5, "{sd} vs {brute}");
    }
    // a degenerate capsule is a sphere
    let s = Shape::from(&CapsuleSpec { a: [0.0, 0.0, 0.1], b: [0.0, 0.0, 0.1], radius: 0.01 });
    assert!((s.signed_distance(&Vector3::new(0.03, 0.0, 0.14)) - 0.04).abs() < 1e-15);
    let hit = s.ray(&Vector3::new(0.0, 0.0, 0.0), &Vector3::new(0.0, 0.0, 1.0)).unwrap();
    assert!((hit - 0.09).abs() < 1e-15);
}

#[test]
fn box_signed_distance_is_the_surface_distance_with_the_inside_negative() {
    let b = a_box();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2000 {
        let x = Vector3::new(0.1, -0.02, 0.15) + Vector3::new(rng.random_range(-0.08..0.08), rng.random_range(-0.08..0.08), rng.random_range(-0.1..0.1));
        let d = b.signed_distance(&x);
        let surf = box_surface_distance(&x, Vector3::new(0.1, -0.02, 0.15), 0.6, [0.03, 0.01, 0.05]);
        assert!((d.abs() - surf).abs() < 1e-12, "{x:?}: {d} vs {surf}");
    }
    // The centre is inside by the smallest half extent; a point 2 cm beyond a face is 2 cm out.
    assert!((b.signed_distance(&Vector3::new(0.1, -0.02, 0.15)) + 0.01).abs() < 1e-15);
    assert!((b.signed_distance(&Vector3::new(0.1, -0.02, 0.22)) - 0.02).abs() < 1e-12);
}

#[test]
fn plane_signed_distance_and_rays_match_closed_forms() {
    let p = Shape::from(&PlaneSpec { point: [0.0, 0.0, 0.1], normal: [0.0, 0.0, 2.0] });
    assert!((p.signed_distance(&Vector3::new(0.3, -1.0, 0.25)) - 0.15).abs() < 1e-15);
    assert!((p.signed_distance(&Vector3::new(0.0, 0.0, 0.05)) + 0.05).abs() < 1e-15);
    let o = Vector3::new(0.0, 0.0, 0.3);
    let d = Vector3::new(1.0, 0.0, -1.0).normalize();
    assert!((p.ray(&o, &d).unwrap() - 0.2 * 2f64.sqrt()).abs() < 1e-12);
    assert_eq!(p.ray(&o, &Vector3::new(0.0, 0.0, 1.0)), None);
}

#[test]
fn rays_hit_where_the_signed_distance_first_changes_sign() {
    let shapes = [a_box(), Shape::from(&PlaneSpec { point: [0.0, 0.2, 0.0], normal: [0.0, -1.0, 0.3] }), a_capsule()];
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    let o = Vector3::new(0.3, -0.15, 0.2);
    let (mut hits, mut misses) = (0, 0);
    for _ in 0..400 {
        let target = Vector3::new(0.1, -0.02, 0.15) + Vector3::new(rng.random_range(-0.06..0.06), rng.random_range(-0.06..0.06), rng.random_range(-0.08..0.08));
        let d = (target - o).normalize();
        for s in &shapes {
            // March in 10 um steps to the first sign change of the signed distance.
            let mut march = None;
            for k in 0..100_000 {
                let t = k as f64 * 1e-5;
                if s.signed_distance(&(o + d * t)) <= 0.0 {
                    march = Some(t);
                    break;
                }
            }
            match (s.ray(&o, &d), march) {
                (Some(t), Some(m)) => {
                    hits += 1;
                    assert!(t <= m + 1e-12 && m - t < 1.1e-5, "{t} vs {m}");
                }
                (None, None) => misses += 1,
                // Beyond the march's 1 m: the hit lies on the surface.
                (Some(t), None) if t > 1.0 => assert!(s.signed_distance(&(o + d * t)).abs() < 1e-12),
                (got, want) => panic!("ray {got:?}, march {want:?}"),
            }
        }
    }
    assert!(hits > 100 && misses > 20, "{hits} hits, {misses} misses");
}

#[test]
fn body_clearance_to_shapes_is_the_exact_minimum_along_the_backbone() {
    let robot = Robot::default_robot();
    let q = [0.004, -0.002, -0.002, 0.0, 0.003, -0.003, -0.002, 0.001, 0.001];
    let frames = robot.frames(&q, false);
    let shapes = [a_box(), Shape::from(&PlaneSpec { point: [-0.05, 0.0, 0.0], normal: [1.0, 0.2, 0.0] })];
    for s in &shapes {
        let got = shapes_clearance(&robot, &frames, std::slice::from_ref(s), &robot.backbone_sigmas(20));
        let dense = robot
            .backbone_sigmas(20_000)
            .iter()
            .map(|&sg| s.signed_distance(&robot.position_at(&frames, sg)) - robot.radius_at(sg))
            .fold(f64::INFINITY, f64::min);
        assert!(got <= dense + 1e-12 && dense - got < 1e-7, "{got} vs {dense}");
    }
    assert_eq!(shapes_clearance(&robot, &frames, &[], &robot.backbone_sigmas(20)), f64::INFINITY);
}

#[test]
fn the_camera_sees_a_wall_and_not_what_is_behind_it() {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.0; 9], false);
    let wall = Shape::from(&PlaneSpec { point: [-0.05, 0.0, 0.0], normal: [1.0, 0.0, 0.0] });
    let behind = continuum_nav_core::obstacles::Sphere::new(Vector3::new(-0.1, 0.0, 0.15), 0.03);
    let cam = DepthCamera::new(&robot, &CameraSpec { width: 41, height: 31, ..Default::default() }).unwrap();
    let seen = cam.sense(&robot, &frames, &[behind], &[wall], 0.0, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert!(seen.points.len() > 100);
    // Every point on the wall (none of the sphere behind it), none on the robot's tube.
    assert!(seen.points.iter().all(|p| (p.x + 0.05).abs() < 1e-9), "a point off the wall");
    assert!(seen.points.iter().all(|p| p.x.hypot(p.y) > 0.012 || p.z > 0.3));
    let without = cam.sense(&robot, &frames, &[behind], &[], 0.0, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    assert!(without.points.iter().any(|p| ((p - behind.center).norm() - 0.03).abs() < 1e-9));
}

const BASE: &str = "duration = 2.0\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n";

#[test]
fn a_box_in_the_scenario_enters_the_clearance_metric() {
    let opts = RunOptions { method: None, seed: Some(1), record: false };
    let plain = run(&Scenario::from_toml(BASE).unwrap(), opts).unwrap();
    // A box the body passes through: the run reports the collision (the box is not sensed).
    let sc = Scenario::from_toml(&format!("{BASE}[[boxes]]\ncenter = [0.0, 0.0, 0.15]\nhalf_extents = [0.05, 0.05, 0.01]\n")).unwrap();
    assert_eq!(Scenario::from_toml(&sc.to_toml().unwrap()).unwrap(), sc);
    let r = run(&sc, opts).unwrap();
    assert!(r.metrics.collided && r.metrics.min_clearance < -0.01, "{}", r.metrics.min_clearance);
    assert!(!plain.metrics.collided);
    // a capsule across the body's path too
    let sc = Scenario::from_toml(&format!("{BASE}[[capsules]]\na = [-0.05, 0.0, 0.15]\nb = [0.05, 0.0, 0.15]\nradius = 0.01\n")).unwrap();
    assert_eq!(Scenario::from_toml(&sc.to_toml().unwrap()).unwrap(), sc);
    let r = run(&sc, opts).unwrap();
    assert!(r.metrics.collided && r.metrics.min_clearance < -0.01, "{}", r.metrics.min_clearance);
}

#[test]
fn bad_shape_values_name_their_key() {
    let cases = [
        ("[[boxes]]\ncenter = [0.0, 0.0, 0.1]\nhalf_extents = [0.01, 0.0, 0.01]\n", "boxes[0].half_extents[1]"),
        ("[[boxes]]\ncenter = [0.0, 0.0, nan]\nhalf_extents = [0.01, 0.01, 0.01]\n", "boxes[0].center[2]"),
        ("[[boxes]]\ncenter = [0.0, 0.0, 0.1]\nhalf_extents = [0.01, 0.01, 0.01]\nyaw = inf\n", "boxes[0].yaw"),
        ("[[boxes]]\ncenter = [0.0, 0.0, 0.1]\n", "half_extents"),
        ("[[planes]]\npoint = [0.0, 0.0, 0.1]\nnormal = [0.0, 0.0, 0.0]\n", "planes[0].normal"),
        ("[[planes]]\npoint = [0.0, 0.0, 0.1]\nnormal = [0.0, 0.0, 1.0]\nradius = 1.0\n", "radius"),
        ("[[capsules]]\na = [0.0, 0.0, 0.1]\nb = [0.0, 0.1, 0.1]\nradius = 0.0\n", "capsules[0].radius"),
        ("[[capsules]]\na = [0.0, 0.0, 0.1]\nb = [0.0, inf, 0.1]\nradius = 0.01\n", "capsules[0].b[1]"),
        ("capsules = [1, 2]\n", "capsules"),
    ];
    for (text, key) in cases {
        let e = Scenario::from_toml(&format!("{BASE}{text}")).unwrap_err().to_string();
        assert!(e.contains(key), "{text}: {e}");
    }
}
