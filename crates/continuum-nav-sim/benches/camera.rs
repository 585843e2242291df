//! Criterion benchmark of one depth-camera frame: 160 x 120 rays (and 320 x 240) cast against a
//! few spheres (and a wall and a box) with the robot's body masked out, the cloud indexed for the
//! navigator.

use continuum_nav_core::obstacles::Sphere;
use continuum_nav_core::Robot;
use continuum_nav_sim::camera::{CameraSpec, DepthCamera};
use continuum_nav_sim::shapes::{BoxSpec, PlaneSpec, Shape};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn camera_frame(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.004, -0.002, -0.002, 0.0, 0.003, -0.003, -0.002, 0.001, 0.001], false);
    let spheres = [
        Sphere::new(Vector3::new(0.06, 0.0, 0.15), 0.02),
        Sphere::new(Vector3::new(-0.05, 0.03, 0.2), 0.03),
        Sphere::new(Vector3::new(0.0, -0.06, 0.1), 0.025),
        Sphere::new(Vector3::new(-0.08, -0.02, 0.25), 0.04),
    ];
    // A wall behind the scene (filling most of the image) and a box beside the robot.
    let shapes = [
        Shape::from(&PlaneSpec { point: [-0.15, 0.0, 0.0], normal: [1.0, 0.1, 0.0] }),
        Shape::from(&BoxSpec { center: [0.05, 0.08, 0.1], half_extents: [0.02, 0.02, 0.04], yaw: 0.3 }),
    ];
    let mut g = c.benchmark_group("depth camera frame (4 spheres, body masked)");
    for (w, h) in [(160, 120), (320, 240)] {
        let spec =
            CameraSpec { position: [0.35, 0.05, 0.18], look_at: [0.0, 0.0, 0.15], width: w, height: h, noise: 0.001, dropout: 0.05, ..Default::default() };
        let cam = DepthCamera::new(&robot, &spec).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let n = cam.ranges(&robot, &frames, &spheres, &[]).iter().filter(|r| !r.is_nan()).count();
        g.bench_function(format!("{w}x{h} rays ({n} points), ranges only"), |b| b.iter(|| cam.ranges(&robot, &frames, &spheres, &[])));
        g.bench_function(format!("{w}x{h} rays ({n} points), cloud + index"), |b| {
            b.iter(|| cam.sense(&robot, &frames, &spheres, &[], 0.0, &mut rng).unwrap().points.len())
        });
        let m = cam.ranges(&robot, &frames, &spheres, &shapes).iter().filter(|r| !r.is_nan()).count();
        g.bench_function(format!("{w}x{h} rays, + wall and box ({m} points), ranges only"), |b| b.iter(|| cam.ranges(&robot, &frames, &spheres, &shapes)));
        g.bench_function(format!("{w}x{h} rays, + wall and box ({m} points), cloud + index"), |b| {
            b.iter(|| cam.sense(&robot, &frames, &spheres, &shapes, 0.0, &mut rng).unwrap().points.len())
        });
    }
    g.finish();
}

criterion_group!(benches, camera_frame);
criterion_main!(benches);
