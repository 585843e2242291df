//! The simulated depth camera against independent references: ranges from the geometric
//! (perpendicular-distance) form of the ray-sphere intersection, occlusion between spheres,
//! masking by the robot's own body checked by dense sampling of the line of sight, noise and
//! dropout reproducible from the seed, and validation errors that name the key.

use continuum_nav_core::obstacles::Sphere;
use continuum_nav_core::Robot;
use continuum_nav_sim::camera::{ray_sphere, CameraSpec, DepthCamera};
use continuum_nav_sim::{run, RunOptions, Scenario};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn spec(position: [f64; 3], look_at: [f64; 3], width: usize, height: usize) -> CameraSpec {
    CameraSpec { position, look_at, width, height, ..Default::default() }
}

/// Range along the unit ray `o + t d` to the sphere from the perpendicular distance (a different
/// route from the quadratic the camera solves), for an origin outside the sphere.
fn geometric_range(o: &Vector3<f64>, d: &Vector3<f64>, s: &Sphere) -> Option<f64> {
    let oc = s.center - o;
    let along = oc.dot(d);
    let perp2 = (oc - d * along).norm_squared();
    (along > 0.0 && perp2 <= s.radius * s.radius).then(|| along - (s.radius * s.radius - perp2).sqrt())
}

#[test]
fn centre_pixel_sees_distance_minus_radius_and_every_pixel_matches_the_closed_form() {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.0; 9], false);
    // The robot (along z through the origin) is behind the sphere as seen from the camera.
    let s = Sphere::new(Vector3::new(0.25, 0.0, 0.15), 0.03);
    let cam = DepthCamera::new(&robot, &spec([0.5, 0.0, 0.15], [0.0, 0.0, 0.15], 31, 21)).unwrap();
    let r = cam.ranges(&robot, &frames, &[s], &[]);
    let centre = 10 * 31 + 15;
    assert!((r[centre] - (0.25 - 0.03)).abs() < 1e-12, "{}", r[centre]);
    let o = cam.origin();
    let mut hits = 0;
    for (k, d) in cam.directions().iter().enumerate() {
        match geometric_range(&o, d, &s) {
            Some(t) => {
                hits += 1;
                assert!((r[k] - t).abs() < 1e-9, "pixel {k}: {} vs {t}", r[k]);
            }
            None => assert!(r[k].is_nan(), "pixel {k} hit {}", r[k]),
        }
    }
    assert!(hits > 20 && hits < 31 * 21, "{hits}");
    assert!((ray_sphere(&o, &Vector3::new(-1.0, 0.0, 0.0), &s.center, s.radius).unwrap() - 0.22).abs() < 1e-15);
    assert_eq!(ray_sphere(&o, &Vector3::new(1.0, 0.0, 0.0), &s.center, s.radius), None);
    // From inside, the surface is met on the way out.
    assert!((ray_sphere(&s.center, &Vector3::new(0.0, 1.0, 0.0), &s.center, s.radius).unwrap() - 0.03).abs() < 1e-15);
}

#[test]
fn range_limits_drop_surfaces_outside_them() {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.0; 9], false);
    let s = Sphere::new(Vector3::new(0.25, 0.0, 0.15), 0.03);
    let mut sp = spec([0.5, 0.0, 0.15], [0.0, 0.0, 0.15], 31, 21);
    sp.max_range = 0.2;
    let cam = DepthCamera::new(&robot, &sp).unwrap();
    assert!(cam.ranges(&robot, &frames, &[s], &[]).iter().all(|r| r.is_nan()));
    sp.max_range = 1.0;
    sp.min_range = 0.23;
    let cam = DepthCamera::new(&robot, &sp).unwrap();
    let r = cam.ranges(&robot, &frames, &[s], &[]);
    assert!(r.iter().filter(|v| !v.is_nan()).all(|&v| v >= 0.23));
    assert!(r[10 * 31 + 15].is_nan());
}

#[test]
fn a_sphere_behind_a_nearer_larger_one_gives_no_points() {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.0; 9], false);
    let cam = DepthCamera::new(&robot, &spec([0.5, 0.0, 0.15], [0.0, 0.0, 0.15], 64, 48)).unwrap();
    let far = Sphere::new(Vector3::new(0.2, 0.0, 0.15), 0.02);
    let near = Sphere::new(Vector3::new(0.3, 0.0, 0.15), 0.05);
    let on = |p: &Vector3<f64>, s: &Sphere| ((p - s.center).norm() - s.radius).abs() < 1e-9;
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let alone = cam.sense(&robot, &frames, &[far], &[], 0.0, &mut rng).unwrap();
    assert!(alone.points.len() > 10 && alone.points.iter().all(|p| on(p, &far)), "{}", alone.points.len());
    let both = cam.sense(&robot, &frames, &[far, near], &[], 0.0, &mut rng).unwrap();
    assert!(!both.points.is_empty() && both.spheres.is_empty());
    assert!(both.points.iter().all(|p| on(p, &near)));
    assert_eq!(both.points.iter().filter(|p| on(p, &far)).count(), 0);
}

/// Smallest distance from the line of sight `o -> p` to the densely sampled backbone, less the
/// body radius.
fn sight_clearance(robot: &Robot, frames: &continuum_nav_core::kinematics::Frames, o: &Vector3<f64>, p: &Vector3<f64>) -> f64 {
    let backbone: Vec<Vector3<f64>> = robot.backbone_sigmas(400).iter().map(|&s| robot.position_at(frames, s)).collect();
    let n = 2000;
    let mut best = f64::INFINITY;
    for k in 0..=n {
        let x = o + (p - o) * (k as f64 / n as f64);
        for b in &backbone {
            best = best.min((x - b).norm());
        }
    }
    best - robot.radius_at(0.0)
}

#[test]
fn the_robot_hides_what_is_behind_it_and_no_point_lies_on_its_tube() {
    let robot = Robot::default_robot();
    let q = [0.004, -0.002, -0.002, 0.0, 0.003, -0.003, -0.002, 0.001, 0.001];
    let frames = robot.frames(&q, false);
    let mid = robot.position_at(&frames, 1.5);
    // A sphere right behind the body's middle as seen from the camera, and one the tube pierces.
    let o = Vector3::new(0.3, 0.02, mid.z);
    let behind = Sphere::new(mid + (mid - o).normalize() * 0.04, 0.025);
    let pierced = Sphere::new(robot.position_at(&frames, 2.5), 0.02);
    let cam = DepthCamera::new(&robot, &spec(o.into(), mid.into(), 80, 60)).unwrap();
    let ranges = cam.ranges(&robot, &frames, &[behind, pierced], &[]);
    let seen = cam.sense(&robot, &frames, &[behind, pierced], &[], 0.0, &mut ChaCha8Rng::seed_from_u64(0)).unwrap();
    // Pixels that see the sphere behind: the closed form without the body, minus those whose line
    // of sight the body cuts (by dense sampling; pixels within sampling error of the silhouette
    // are not judged).
    let mut masked = 0;
    let mut visible = 0;
    for (k, d) in cam.directions().iter().enumerate() {
        let Some(t) = geometric_range(&o, d, &behind) else { continue };
        if geometric_range(&o, d, &pierced).is_some_and(|tp| tp < t) {
            continue;
        }
        let c = sight_clearance(&robot, &frames, &o, &(o + d * t));
        if c < -1e-3 {
            masked += 1;
            assert!(ranges[k].is_nan(), "pixel {k} sees through the body (clearance {c})");
        } else if c > 1e-3 {
            visible += 1;
            assert!((ranges[k] - t).abs() < 1e-9, "pixel {k}: {} vs {t}", ranges[k]);
        }
    }
    assert!(masked > 20 && visible > 20, "masked {masked}, visible {visible}");
    assert!(!seen.points.is_empty());
    for p in seen.points.iter() {
        assert!(sight_clearance(&robot, &frames, &o, p) > -1e-3, "a point behind or on the tube: {p:?}");
        let on_tube = robot.backbone_sigmas(400).iter().map(|&s| (robot.position_at(&frames, s) - p).norm()).fold(f64::INFINITY, f64::min);
        assert!(on_tube > robot.radius_at(0.0) - 1e-3, "a point on the tube: {p:?}");
    }
}

#[test]
fn noise_and_dropout_are_reproducible_from_the_seed() {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.0; 9], false);
    let s = Sphere::new(Vector3::new(0.25, 0.0, 0.15), 0.05);
    let clean = DepthCamera::new(&robot, &spec([0.5, 0.0, 0.15], [0.0, 0.0, 0.15], 120, 90)).unwrap();
    let mut sp = clean.spec.clone();
    sp.noise = 0.002;
    sp.dropout = 0.3;
    let noisy = DepthCamera::new(&robot, &sp).unwrap();
    let see = |cam: &DepthCamera, seed| cam.sense(&robot, &frames, &[s], &[], 0.0, &mut ChaCha8Rng::seed_from_u64(seed)).unwrap();
    let (a, b, c) = (see(&noisy, 7), see(&noisy, 7), see(&noisy, 8));
    assert_eq!(a.points.points(), b.points.points());
    assert_ne!(a.points.points(), c.points.points());
    let n = see(&clean, 7).points.len() as f64;
    let kept = a.points.len() as f64 / n;
    assert!((kept - 0.7).abs() < 0.05, "kept {kept} of {n}");
    // The range error along each ray: mean ~0, standard deviation ~ sigma.
    let o = noisy.origin();
    let errs: Vec<f64> = a
        .points
        .iter()
        .map(|p| {
            let d = (p - o).normalize();
            (p - o).norm() - geometric_range(&o, &d, &s).unwrap_or((s.center - o).norm())
        })
        .collect();
    let m = errs.iter().sum::<f64>() / errs.len() as f64;
    let sd = (errs.iter().map(|e| (e - m) * (e - m)).sum::<f64>() / errs.len() as f64).sqrt();
    assert!(m.abs() < 2e-4 && (sd / 0.002 - 1.0).abs() < 0.1, "mean {m}, sd {sd}");
}

const BASE: &str = "duration = 0.3\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n[[obstacles]]\ncenter = [0.06, 0.0, 0.15]\nradius = 0.02\n";

#[test]
fn bad_camera_values_name_their_key() {
    let cases = [
        ("width = 0", "sensor.camera.width"),
        ("height = 5000", "sensor.camera.height"),
        ("horizontal_fov = 3.2", "sensor.camera.horizontal_fov"),
        ("min_range = -0.1", "sensor.camera.min_range"),
        ("min_range = 0.5\nmax_range = 0.4", "sensor.camera.max_range"),
        ("noise = nan", "sensor.camera.noise"),
        ("dropout = 1.5", "sensor.camera.dropout"),
        ("position = [0.1, 0.0, 0.1]\nlook_at = [0.1, 0.0, 0.1]", "sensor.camera.look_at"),
        ("up = [-1.0, 0.0, 0.0]", "sensor.camera.up"),
        ("position = [0.0, 0.0, inf]", "sensor.camera.position[2]"),
        ("body_samples = 0", "sensor.camera.body_samples"),
        ("widht = 3", "widht"),
        ("look_at = [0.0, 0.0]", "sensor.camera.look_at"),
    ];
    for (line, key) in cases {
        let e = Scenario::from_toml(&format!("{BASE}[sensor.camera]\n{line}\n")).unwrap_err().to_string();
        assert!(e.contains(key), "{line}: {e}");
    }
    let e = Scenario::from_toml(&format!("{BASE}[sensor]\ncamera = [1, 2]\n")).unwrap_err().to_string();
    assert!(e.contains("sensor.camera"), "{e}");
}

#[test]
fn a_scenario_with_a_camera_navigates_on_its_cloud_and_round_trips() {
    let cam = "[sensor.camera]\nposition = [0.35, 0.0, 0.15]\nlook_at = [0.0, 0.0, 0.15]\nwidth = 64\nheight = 48\n";
    let base = BASE.replace("duration = 0.3", "duration = 2.0");
    let sc = Scenario::from_toml(&format!("{base}{cam}")).unwrap();
    assert!(sc.sensor.camera.is_some());
    assert_eq!(Scenario::from_toml(&sc.to_toml().unwrap()).unwrap(), sc);
    assert_eq!(Scenario::from_json(&sc.to_json().unwrap()).unwrap(), sc);
    let opts = RunOptions { method: None, seed: Some(1), record: false };
    let a = run(&sc, opts).unwrap();
    assert_eq!(a.metrics.ticks, run(&sc, opts).unwrap().metrics.ticks);
    assert_eq!(a.arrays.clearance, run(&sc, opts).unwrap().arrays.clearance);
    // The camera is the obstacle model: the run differs from the same scenario without it.
    let plain = run(&Scenario::from_toml(&base).unwrap(), opts).unwrap();
    assert_ne!(a.arrays.clearance, plain.arrays.clearance);
}
