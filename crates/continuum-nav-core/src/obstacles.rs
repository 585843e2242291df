//! Obstacles as the navigator sees them: spheres and point clouds, mixed freely, and the closest
//! body point to each. Point queries go through the cloud's spatial index ([`PointCloud`]).

use nalgebra::Vector3;

pub use crate::cloud::PointCloud;
use crate::error::{check_coordinates, invalid, Result};
use crate::kinematics::{Frames, Robot};

/// A sphere obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sphere {
    pub center: Vector3<f64>,
    pub radius: f64,
    /// Velocity of the centre \[m/s\] as far as it is known (zero: static or unknown). Only the
    /// safety filter uses it, to keep clear of obstacles that close in.
    pub velocity: Vector3<f64>,
    /// How far the true velocity may be off `velocity` along any direction \[m/s\] (the
    /// tracker's bound: its speed bound for a sphere just seen, a multiple of the velocity's
    /// standard error under detection noise). The safety filter takes the worst case.
    pub speed_uncertainty: f64,
}

impl Sphere {
    pub fn new(center: Vector3<f64>, radius: f64) -> Self {
        Sphere { center, radius, velocity: Vector3::zeros(), speed_uncertainty: 0.0 }
    }
}

/// What the navigator is handed in one tick: spheres and/or points (each point an obstacle of
/// zero radius), the points indexed once when the cloud is built.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Obstacles {
    pub spheres: Vec<Sphere>,
    pub points: PointCloud,
}

/// Closest approach between the body and one obstacle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// Body coordinate of the closest backbone point.
    pub sigma: f64,
    /// That backbone point \[m\].
    pub body: Vector3<f64>,
    /// Closest point of the obstacle's surface \[m\].
    pub surface: Vector3<f64>,
    /// Clearance: distance from the body surface to the obstacle surface \[m\] (negative inside).
    pub clearance: f64,
}

impl Obstacles {
    /// From (K, 4) rows `x, y, z, r` and (M, 3) rows of points, row-major.
    pub fn from_rows(spheres: &[f64], points: &[f64]) -> Result<Self> {
        if !spheres.len().is_multiple_of(4) {
            return Err(invalid("spheres", "rows of 4 values (x, y, z, r)", format!("{} values", spheres.len())));
        }
        if !points.len().is_multiple_of(3) {
            return Err(invalid("points", "rows of 3 values (x, y, z)", format!("{} values", points.len())));
        }
        check_coordinates("spheres", spheres)?;
        let points = PointCloud::from_rows(points, None)?;
        let spheres = spheres
            .chunks_exact(4)
            .enumerate()
            .map(|(k, c)| {
                if c[3] > 0.0 {
                    Ok(Sphere::new(Vector3::new(c[0], c[1], c[2]), c[3]))
                } else {
                    Err(invalid(&format!("spheres[{k}] radius"), "a positive radius", c[3]))
                }
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(Obstacles { spheres, points })
    }

    /// Spheres only.
    pub fn from_spheres(spheres: Vec<Sphere>) -> Self {
        Obstacles { spheres, points: PointCloud::default() }
    }

    pub fn is_empty(&self) -> bool {
        self.spheres.is_empty() && self.points.is_empty()
    }

    /// Velocity of obstacle group `g` (zero for the point cloud).
    pub fn velocity(&self, g: usize) -> Vector3<f64> {
        self.spheres.get(g).map_or(Vector3::zeros(), |s| s.velocity)
    }

    /// The bound on the error of [`Obstacles::velocity`] of obstacle `g` \[m/s\] (0 for the
    /// point cloud: its points carry their own, [`PointCloud::motion`]).
    pub fn speed_uncertainty(&self, g: usize) -> f64 {
        self.spheres.get(g).map_or(0.0, |s| s.speed_uncertainty)
    }

    /// The `k` cloud points nearest to `x` (fewer if the cloud is smaller), with their distances,
    /// by increasing distance (ties by point index).
    pub fn nearest_points(&self, x: &Vector3<f64>, k: usize) -> Vec<(f64, Vector3<f64>)> {
        self.points.nearest_k(x, k)
    }

    /// Number of separate obstacles (each sphere, and the point cloud as one).
    pub fn groups(&self) -> usize {
        self.spheres.len() + usize::from(!self.points.is_empty())
    }

    /// Distance from `p` to the surface of obstacle group `g` and the closest surface point.
    pub fn surface_distance(&self, g: usize, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        if g < self.spheres.len() {
            let s = &self.spheres[g];
            let d = p - s.center;
            let n = d.norm();
            let dir = if n > 1e-12 { d / n } else { Vector3::z() };
            (n - s.radius, s.center + dir * s.radius)
        } else {
            self.points.nearest(p)
        }
    }
}

/// Body point sigma paired with the closest surface point of obstacle group `g`.
pub fn contact_at(robot: &Robot, frames: &Frames, obstacles: &Obstacles, g: usize, sigma: f64) -> Contact {
    let body = robot.position_at(frames, sigma);
    let (d, surface) = obstacles.surface_distance(g, &body);
    Contact { sigma, body, surface, clearance: d - robot.radius_at(sigma) }
}

/// Finds the closest approach of the body to obstacle group `g`: samples `sigmas`, then refines
/// around the best sample by golden-section search on the continuous backbone.
pub fn closest_contact(robot: &Robot, frames: &Frames, obstacles: &Obstacles, g: usize, sigmas: &[f64], refine: bool) -> Contact {
    let samples = BodySamples::new(robot, frames, sigmas);
    samples.closest(robot, frames, obstacles, g, refine)
}

/// [`closest_contact`] for every obstacle group, sampling the body once for all of them.
pub fn closest_contacts(robot: &Robot, frames: &Frames, obstacles: &Obstacles, sigmas: &[f64], refine: bool) -> Vec<Contact> {
    let samples = BodySamples::new(robot, frames, sigmas);
    (0..obstacles.groups()).map(|g| samples.closest(robot, frames, obstacles, g, refine)).collect()
}

/// Backbone points and body radii at a set of body coordinates, shared by every obstacle.
pub struct BodySamples<'a> {
    sigmas: &'a [f64],
    points: Vec<Vector3<f64>>,
    radii: Vec<f64>,
}

impl<'a> BodySamples<'a> {
    pub fn new(robot: &Robot, frames: &Frames, sigmas: &'a [f64]) -> Self {
        let points = sigmas.iter().map(|&s| robot.position_at(frames, s)).collect();
        let radii = sigmas.iter().map(|&s| robot.radius_at(s)).collect();
        BodySamples { sigmas, points, radii }
    }

    /// The closest sample to group `g`, refined on the continuous backbone when `refine`.
    pub fn closest(&self, robot: &Robot, frames: &Frames, obstacles: &Obstacles, g: usize, refine: bool) -> Contact {
        let sigmas = self.sigmas;
        let eval = |sigma: f64| {
            let c = contact_at(robot, frames, obstacles, g, sigma);
            (c.clearance, c.body, c.surface)
        };
        let mut best_k = 0;
        let mut best = (f64::INFINITY, Vector3::zeros(), Vector3::zeros());
        for (k, (body, rb)) in self.points.iter().zip(&self.radii).enumerate() {
            let (d, surface) = obstacles.surface_distance(g, body);
            let clearance = d - rb;
            if clearance < best.0 {
                best = (clearance, *body, surface);
                best_k = k;
            }
        }
        let mut sigma = sigmas[best_k];
        if refine && sigmas.len() > 1 {
            let lo = sigmas[best_k.saturating_sub(1)];
            let hi = sigmas[(best_k + 1).min(sigmas.len() - 1)];
            let (mut a, mut b) = (lo, hi);
            const G: f64 = 0.618_033_988_749_894_8;
            let mut x1 = b - G * (b - a);
            let mut x2 = a + G * (b - a);
            let mut f1 = eval(x1).0;
            let mut f2 = eval(x2).0;
            // 16 golden steps shrink a one-sample bracket (<= 0.2 in sigma) below 1e-4: micrometres.
            for _ in 0..16 {
                if f1 < f2 {
                    b = x2;
                    x2 = x1;
                    f2 = f1;
                    x1 = b - G * (b - a);
                    f1 = eval(x1).0;
                } else {
                    a = x1;
                    x1 = x2;
                    f1 = f2;
                    x2 = a + G * (b - a);
                    f2 = eval(x2).0;
                }
            }
            let s = 0.5 * (a + b);
            let e = eval(s);
            if e.0 < best.0 {
                best = e;
                sigma = s;
            }
        }
        Contact { sigma, body: best.1, surface: best.2, clearance: best.0 }
    }
}
