//! Criterion benchmark of the camera map (`[sensor.map]`): one 160 x 120 frame integrated
//! (clusters, hits, shadow, carving, the cloud for the navigator), with the cell table hashed by
//! rustc-hash's Fx (the default), the hand-written [`KeyHash`] and std's SipHash; a closest-point
//! query on the map's cloud; one frame at the previous default voxel (2 mm) too; and the whole camera tick (frame rendered + integrated). Prints the
//! memory of the scene's map and of a fully stored 1 m^3 workspace at the map's voxel and at 2 mm.

use std::hash::{BuildHasher, RandomState};

use continuum_nav_core::map::{BodyBall, DepthFrame, KeyHash, MapConfig, VoxelMap};
use continuum_nav_core::obstacles::Sphere;
use continuum_nav_core::Robot;
use continuum_nav_sim::camera::{CameraSpec, DepthCamera};
use continuum_nav_sim::camera_map::CameraMap;
use continuum_nav_sim::sensor::SensorSpec;
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

fn scene() -> (Robot, Vec<f64>, Vec<Sphere>, CameraSpec) {
    let robot = Robot::uniform(3, 0.1, 0.01, 0.012).unwrap();
    let q = vec![0.004, -0.002, -0.002, 0.0, 0.003, -0.003, -0.002, 0.001, 0.001];
    let spheres = vec![
        Sphere::new(Vector3::new(0.06, 0.0, 0.15), 0.02),
        Sphere::new(Vector3::new(-0.05, 0.03, 0.2), 0.03),
        Sphere::new(Vector3::new(0.0, -0.06, 0.1), 0.025),
        Sphere::new(Vector3::new(-0.06, -0.03, 0.25), 0.035),
    ];
    let spec = CameraSpec { position: [0.3, 0.05, 0.2], look_at: [0.0, 0.0, 0.15], horizontal_fov: 1.2, noise: 5e-4, dropout: 0.02, ..Default::default() };
    (robot, q, spheres, spec)
}

fn integrate<S: BuildHasher + Default>(c: &mut Criterion, name: &str, frames: &[Vec<DepthFrame>], balls: &[BodyBall], voxel: f64) {
    let cfg = MapConfig { enabled: true, voxel, ..Default::default() };
    let mut map = VoxelMap::<S>::with_hasher(cfg).unwrap();
    // Warm: the map of a few frames, as in a run.
    for (i, f) in frames.iter().enumerate() {
        map.integrate(f, balls, 0.01 * i as f64).unwrap();
    }
    let mut i = frames.len();
    c.bench_function(&format!("camera map: integrate one 160x120 frame ({name}, {} mm voxels)", voxel * 1e3), |b| {
        b.iter(|| {
            i += 1;
            map.integrate(&frames[i % frames.len()], balls, 0.01 * i as f64).unwrap().exported
        })
    });
}

fn camera_map(c: &mut Criterion) {
    let (robot, q, spheres, spec) = scene();
    let frames_t = robot.frames(&q, false);
    let sensor = SensorSpec { camera: Some(spec.clone()), map: MapConfig { enabled: true, ..Default::default() }, ..Default::default() };
    let mut cm = CameraMap::of(&robot, &sensor).unwrap().unwrap();
    let cam = DepthCamera::new(&robot, &spec).unwrap();
    let balls = cm.body_balls(&robot, &frames_t);
    let mut rng = ChaCha8Rng::seed_from_u64(0);
    let frames: Vec<Vec<DepthFrame>> = (0..8).map(|_| vec![cam.frame(&robot, &frames_t, &spheres, &[], &mut rng).unwrap()]).collect();
    let voxel = MapConfig::default().voxel;
    integrate::<rustc_hash::FxBuildHasher>(c, "rustc-hash Fx", &frames, &balls, voxel);
    // The previous default voxel, beside it in the same run.
    integrate::<rustc_hash::FxBuildHasher>(c, "rustc-hash Fx", &frames, &balls, 0.002);
    integrate::<KeyHash>(c, "hand-written KeyHash", &frames, &balls, voxel);
    integrate::<RandomState>(c, "std SipHash", &frames, &balls, voxel);
    for i in 0..8 {
        cm.sense(&robot, &frames_t, &spheres, &[], 0.01 * i as f64, &mut rng).unwrap();
    }
    let cloud = cm.map.cloud().clone();
    let (occ, unk) = cm.map.counts();
    let x = robot.position_at(&frames_t, 1.5);
    c.bench_function(&format!("camera map: closest occupied/unknown point to a body point ({} points)", cloud.len()), |b| b.iter(|| cm.closest(&x).0));
    let mut t = 0.08;
    c.bench_function("camera map: whole camera tick (render 160x120 + integrate + cloud)", |b| {
        b.iter(|| {
            t += 0.01;
            cm.sense(&robot, &frames_t, &spheres, &[], t, &mut rng).unwrap().points.len()
        })
    });
    let per_cell = VoxelMap::<rustc_hash::FxBuildHasher>::CELL_BYTES;
    // A fully stored 1 m^3 at the map's voxel and at 2 mm (the figure).
    let full = |h: f64| (1.0 / h).powi(3) * per_cell as f64 / 1e9;
    println!(
        "camera map memory: scene {occ} occupied + {unk} unknown cells, table {} KiB; {per_cell} B per stored cell, so a 1 m^3 workspace with every cell stored: {:.2} GB at the map's {} mm, {:.2} GB at 2 mm",
        cm.map.memory_bytes() / 1024,
        full(cm.map.config.voxel),
        cm.map.config.voxel * 1e3,
        full(0.002)
    );
}

criterion_group!(benches, camera_map);
criterion_main!(benches);
