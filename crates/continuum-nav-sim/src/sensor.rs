//! Simulated sensors: 3-DOF tip position trackers (eq. 11.9 plus Gaussian noise, with missing
//! readings and outliers for fault injection) and a range-limited obstacle sensor (the
//! environment is unknown: the navigator only gets what this sensor reports).

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use serde::{Deserialize, Serialize};

use continuum_nav_core::map::MapConfig;
use continuum_nav_core::obstacles::{Obstacles, PointCloud, Sphere};
use continuum_nav_core::{Result, Robot};

use crate::body::Backbone;
use crate::camera::CameraSpec;
use crate::scenario::checks::{check_nonneg, check_prob, scenario_err};

/// How the obstacle sensor reports what it sees.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ObstacleModel {
    /// Whole spheres (centre and radius) once any part is within range.
    #[default]
    Spheres,
    /// Points sampled on the visible part of each sphere's surface.
    Points,
}

/// Most surface points the simulated sensor samples per sphere (bounds the allocation).
pub const MAX_POINTS_PER_OBSTACLE: usize = 100_000;

/// `[sensor]`: the tip position sensors and the obstacle sensor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Standard deviation of each tip-position coordinate \[m\].
    pub noise: f64,
    /// Probability that a tip reading is missing in a tick.
    pub dropout: f64,
    /// Probability that a tip reading is an outlier.
    pub outlier_rate: f64,
    /// Standard deviation of an outlier's error \[m\].
    pub outlier_scale: f64,
    /// Obstacles are seen when their surface is within this distance of the body surface \[m\].
    pub obstacle_range: f64,
    pub obstacle_model: ObstacleModel,
    /// Surface points per sphere for `obstacle_model = "points"`.
    pub points_per_obstacle: usize,
    /// Standard deviation of the obstacle sensor's position error \[m\].
    pub obstacle_noise: f64,
    /// Edge of the voxels the sensed points are down-sampled on \[m\] (0: off); the clearance
    /// error this adds, at most half a voxel diagonal, is added to the safety margin.
    pub voxel_size: f64,
    /// `[sensor.camera]`: when present the obstacles are what this depth camera sees (a point
    /// cloud), not `obstacle_model`'s.
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "crate::scenario::tables::table_opt")]
    pub camera: Option<CameraSpec>,
    /// `[[sensor.cameras]]`: further depth cameras, fused with `camera` (if any) by the map.
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "crate::scenario::tables::tables")]
    pub cameras: Vec<CameraSpec>,
    /// `[sensor.map]`: the map the camera frames are fused into (`enabled = true`; off, the
    /// navigator gets each frame's points, one camera only).
    #[serde(default, skip_serializing_if = "is_default_map", deserialize_with = "crate::scenario::tables::table")]
    pub map: MapConfig,
}

fn is_default_map(m: &MapConfig) -> bool {
    *m == MapConfig::default()
}

impl Default for SensorSpec {
    fn default() -> Self {
        SensorSpec {
            noise: 1e-3,
            dropout: 0.0,
            outlier_rate: 0.0,
            outlier_scale: 0.02,
            obstacle_range: 0.08,
            obstacle_model: ObstacleModel::Spheres,
            points_per_obstacle: 64,
            obstacle_noise: 0.0,
            voxel_size: 0.0,
            camera: None,
            cameras: Vec::new(),
            map: MapConfig::default(),
        }
    }
}

impl SensorSpec {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<()> {
        check_nonneg("sensor.noise", self.noise)?;
        // Its square is the estimator's default measurement variance (at most 1e6 m^2).
        if self.noise > 1e3 {
            return Err(scenario_err("sensor.noise", "at most 1e3 m (its square is the estimator's measurement variance)", self.noise));
        }
        check_prob("sensor.dropout", self.dropout)?;
        check_prob("sensor.outlier_rate", self.outlier_rate)?;
        check_nonneg("sensor.outlier_scale", self.outlier_scale)?;
        check_nonneg("sensor.obstacle_range", self.obstacle_range)?;
        check_nonneg("sensor.obstacle_noise", self.obstacle_noise)?;
        check_nonneg("sensor.voxel_size", self.voxel_size)?;
        if !(1..=MAX_POINTS_PER_OBSTACLE).contains(&self.points_per_obstacle) {
            return Err(scenario_err("sensor.points_per_obstacle", &format!("a count in [1, {MAX_POINTS_PER_OBSTACLE}]"), self.points_per_obstacle));
        }
        if let Some(c) = &self.camera {
            c.validate()?;
        }
        for (i, c) in self.cameras.iter().enumerate() {
            c.validate_at(&format!("sensor.cameras[{i}]"))?;
        }
        self.map.validate().map_err(|e| match e {
            continuum_nav_core::Error::InvalidArgument { name, expected, got } => scenario_err(&format!("sensor.map.{name}"), &expected, got),
            other => other,
        })?;
        if !self.map.enabled && self.cameras.len() + usize::from(self.camera.is_some()) > 1 {
            return Err(scenario_err("sensor.map.enabled", "true with several cameras (their frames are fused by the map)", "false"));
        }
        if self.camera.is_none() && !self.cameras.is_empty() && !self.map.enabled {
            return Err(scenario_err("sensor.map.enabled", "true with [[sensor.cameras]] (their frames are fused by the map)", "false"));
        }
        Ok(())
    }
}

/// Tip position sensors with seeded noise.
#[derive(Debug, Clone)]
pub struct TipSensor {
    pub noise: f64,
    pub dropout: f64,
    pub outlier_rate: f64,
    pub outlier_scale: f64,
}

impl TipSensor {
    pub fn from_spec(s: &SensorSpec) -> Self {
        TipSensor { noise: s.noise, dropout: s.dropout, outlier_rate: s.outlier_rate, outlier_scale: s.outlier_scale }
    }

    /// Readings of the true tips (3N values; a missing reading is a NaN row).
    pub fn read(&self, tips: &[Vector3<f64>], rng: &mut ChaCha8Rng, out: &mut [f64]) {
        for (i, tip) in tips.iter().enumerate() {
            // Always draw the same number of variates per tip so that enabling faults does not
            // reshuffle the noise of the other readings.
            let drop: f64 = rng.random();
            let outl: f64 = rng.random();
            let mut e = [0.0; 3];
            let mut o = [0.0; 3];
            for k in 0..3 {
                e[k] = StandardNormal.sample(rng);
                o[k] = StandardNormal.sample(rng);
            }
            for k in 0..3 {
                out[3 * i + k] = if drop < self.dropout {
                    f64::NAN
                } else {
                    let big = if outl < self.outlier_rate { o[k] * self.outlier_scale } else { 0.0 };
                    tip[k] + e[k] * self.noise + big
                };
            }
        }
    }
}

pub use continuum_nav_core::cloud::fibonacci_sphere;

/// Range-limited obstacle sensor on the robot's body.
#[derive(Debug, Clone)]
pub struct ObstacleSensor {
    pub range: f64,
    pub model: ObstacleModel,
    pub noise: f64,
    /// Down-sampling voxel edge \[m\] (0: off).
    pub voxel_size: f64,
    unit: Vec<Vector3<f64>>,
    sigmas: Vec<f64>,
}

impl ObstacleSensor {
    pub fn from_spec(robot: &Robot, s: &SensorSpec) -> Self {
        ObstacleSensor {
            range: s.obstacle_range,
            model: s.obstacle_model,
            noise: s.obstacle_noise,
            voxel_size: s.voxel_size,
            unit: fibonacci_sphere(s.points_per_obstacle),
            sigmas: robot.backbone_sigmas(10),
        }
    }

    /// Body coordinates at which the sensor looks from the body.
    pub fn sigmas(&self) -> &[f64] {
        &self.sigmas
    }

    /// What the sensor reports of the true `spheres`, seen from the true body, at each of [`ObstacleSensor::sigmas`].
    pub fn sense<B: Backbone + ?Sized>(&self, robot: &Robot, true_body: &B, spheres: &[Sphere], rng: &mut ChaCha8Rng) -> Obstacles {
        let body: Vec<(Vector3<f64>, f64)> = self.sigmas.iter().map(|&s| (true_body.point(robot, s), robot.radius_at(s))).collect();
        let mut seen = Obstacles::default();
        let mut points = Vec::new();
        let clearance = |x: &Vector3<f64>| body.iter().map(|(p, r)| (p - x).norm() - r).fold(f64::INFINITY, f64::min);
        for s in spheres {
            if clearance(&s.center) - s.radius > self.range {
                continue;
            }
            let mut jitter = || -> Vector3<f64> {
                if self.noise > 0.0 {
                    Vector3::new(StandardNormal.sample(rng), StandardNormal.sample(rng), StandardNormal.sample(rng)) * self.noise
                } else {
                    Vector3::zeros()
                }
            };
            match self.model {
                ObstacleModel::Spheres => seen.spheres.push(Sphere::new(s.center + jitter(), s.radius)),
                ObstacleModel::Points => {
                    for u in &self.unit {
                        let x = s.center + u * s.radius;
                        // Only the part of the surface within range of the body is seen.
                        if clearance(&x) <= self.range {
                            points.push(x + jitter());
                        }
                    }
                }
            }
        }
        if !points.is_empty() {
            seen.points = match PointCloud::downsampled(points.clone(), self.voxel_size) {
                Ok(cloud) if self.voxel_size > 0.0 => cloud,
                _ => PointCloud::new(points),
            };
        }
        seen
    }
}
