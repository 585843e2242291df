//! The simulated obstacle sensor's point clouds: `sensor.voxel_size` down-samples what it reports,
//! states its clearance bound (which the safety rows add to the margin) and keeps to it; a bad
//! value names its key.

use continuum_nav_core::cloud::brute_nearest;
use continuum_nav_core::obstacles::Sphere;
use continuum_nav_core::Robot;
use continuum_nav_sim::sensor::{ObstacleModel, ObstacleSensor, SensorSpec};
use continuum_nav_sim::Scenario;
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

#[test]
fn a_negative_voxel_size_names_its_key() {
    let e = Scenario::from_toml("[[goals]]\nposition = [0.05, 0.0, 0.25]\n[sensor]\nvoxel_size = -0.001\n").unwrap_err().to_string();
    assert!(e.starts_with("scenario: sensor.voxel_size: expected"), "{e}");
}

#[test]
fn downsampled_sensor_points_keep_to_the_stated_bound() {
    let robot = Robot::default_robot();
    let frames = robot.frames(&[0.0; 9], false);
    let spheres = [Sphere::new(Vector3::new(0.04, 0.0, 0.15), 0.02)];
    let spec = |voxel_size| SensorSpec { obstacle_model: ObstacleModel::Points, points_per_obstacle: 4000, voxel_size, ..Default::default() };
    let sense = |voxel_size| ObstacleSensor::from_spec(&robot, &spec(voxel_size)).sense(&robot, &frames, &spheres, &mut ChaCha8Rng::seed_from_u64(0));
    let full = sense(0.0);
    let h = 0.004;
    let coarse = sense(h);
    assert_eq!(full.points.distance_error(), 0.0);
    assert_eq!(coarse.points.distance_error(), 0.5 * 3f64.sqrt() * h);
    assert!(!coarse.points.is_empty() && coarse.points.len() < full.points.len() / 4, "{} of {}", coarse.points.len(), full.points.len());
    for p in full.points.iter() {
        assert!(brute_nearest(&coarse.points, p).0 <= coarse.points.distance_error() * (1.0 + 1e-12));
    }
    for p in coarse.points.iter() {
        assert!(brute_nearest(&full.points, p).0 <= coarse.points.distance_error() * (1.0 + 1e-12));
    }
}
