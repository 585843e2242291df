//! The robot's depth cameras (`[sensor.camera]` and `[[sensor.cameras]]`) fused into the core's
//! voxel map (`[sensor.map]`, [`continuum_nav_core::map`]): each tick every camera takes a frame
//! (pixels on the robot's body flagged, as a self-filter does), the map integrates them with the
//! body (freed, and the range the cloud is cut to), and the navigator gets the map's cloud with its
//! per-point motion instead of the frame's points.
//!
//! The body the map masks and frees is the true one (what the simulated camera's self-filter
//! sees); a robot would use its estimated body grown by the estimate's error.

use std::time::Instant;

use nalgebra::Vector3;
use rand_chacha::ChaCha8Rng;

use continuum_nav_core::map::{BodyBall, IntegrateStats, VoxelMap};
use continuum_nav_core::obstacles::{Obstacles, Sphere};
use continuum_nav_core::{Result, Robot};

use crate::body::Backbone;
use crate::camera::DepthCamera;
use crate::sensor::SensorSpec;
use crate::shapes::Shape;

/// Body samples per segment for masking (about 5 mm apart on the bench robots).
const BODY_SAMPLES: usize = 20;

/// The cameras and their map.
#[derive(Debug, Clone)]
pub struct CameraMap {
    pub cameras: Vec<DepthCamera>,
    pub map: VoxelMap,
    sigmas: Vec<f64>,
    pub last: IntegrateStats,
    /// Wall time of the last tick's frames and of its integration \[s\].
    pub timing: (f64, f64),
}

impl CameraMap {
    /// The map of a validated `[sensor]` table: None without a camera or with `map.enabled = false`.
    pub fn of(robot: &Robot, sensor: &SensorSpec) -> Result<Option<Self>> {
        if !sensor.map.enabled || (sensor.camera.is_none() && sensor.cameras.is_empty()) {
            return Ok(None);
        }
        let cameras = sensor.camera.iter().chain(&sensor.cameras).map(|c| DepthCamera::build(robot, c)).collect::<Result<Vec<_>>>()?;
        let mut config = sensor.map.clone();
        // The carving tolerance covers the noisiest camera.
        config.range_noise = cameras.iter().map(|c| c.spec.noise).fold(config.range_noise, f64::max);
        Ok(Some(CameraMap {
            cameras,
            map: VoxelMap::new(config)?,
            sigmas: robot.backbone_sigmas(BODY_SAMPLES),
            last: IntegrateStats::default(),
            timing: (0.0, 0.0),
        }))
    }

    /// The robot's body as the map takes it: balls on the backbone \[m\].
    pub fn body_balls<B: Backbone + ?Sized>(&self, robot: &Robot, body: &B) -> Vec<BodyBall> {
        self.sigmas.iter().map(|&s| BodyBall { center: body.point(robot, s), radius: robot.radius_at(s) }).collect()
    }

    /// One tick at time `t` \[s\]: every camera's frame of the scene (noise from `rng`, camera
    /// by camera), fused; the obstacles the navigator gets (the map's cloud, no spheres).
    pub fn sense<B: Backbone + ?Sized>(
        &mut self,
        robot: &Robot,
        body: &B,
        spheres: &[Sphere],
        shapes: &[Shape],
        t: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Obstacles> {
        let t0 = Instant::now();
        let frames = self.cameras.iter().map(|c| c.frame(robot, body, spheres, shapes, rng)).collect::<Result<Vec<_>>>()?;
        let t1 = Instant::now();
        let balls = self.body_balls(robot, body);
        self.last = self.map.integrate(&frames, &balls, t)?;
        self.timing = ((t1 - t0).as_secs_f64(), t1.elapsed().as_secs_f64());
        Ok(Obstacles { spheres: Vec::new(), points: self.map.cloud().clone() })
    }

    /// Closest occupied or unknown point of the map to `p` and its distance \[m\].
    pub fn closest(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        self.map.closest(p)
    }
}
