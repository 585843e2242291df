//! The robot's true body as a plant shows it to the sensors and the metrics: exact
//! constant-curvature arcs ([`Frames`] of the true tendon state), or a centreline sampled on a
//! physical plant (the Cosserat rod), linear between its samples.
//!
//! Everything that looks at the true body (the obstacle sensor, the depth camera's body mask,
//! the clearance metric) asks a [`Backbone`] for points, so that one code path serves every plant.

use nalgebra::Vector3;

use continuum_nav_core::kinematics::Frames;
use continuum_nav_core::obstacles::{closest_contacts, Obstacles, Sphere};
use continuum_nav_core::{Error, Result, Robot};

use crate::shapes::Shape;

/// A backbone: the centreline point at body coordinate sigma in \[0, N\].
pub trait Backbone {
    /// Centreline point \[m\] at `sigma`.
    fn point(&self, robot: &Robot, sigma: f64) -> Vector3<f64>;
}

impl Backbone for Frames {
    fn point(&self, robot: &Robot, sigma: f64) -> Vector3<f64> {
        robot.position_at(self, sigma)
    }
}

/// A centreline sampled at increasing body coordinates (a physical plant's shape).
#[derive(Debug, Clone, PartialEq)]
pub struct SampledBody {
    /// Body coordinates of the samples, increasing from 0 to N.
    pub sigmas: Vec<f64>,
    /// Centreline point \[m\] at each of `sigmas`.
    pub points: Vec<Vector3<f64>>,
    /// End of every segment \[m\] (N points): what the tip trackers see.
    pub tips: Vec<Vector3<f64>>,
}

impl SampledBody {
    /// A validated sampled body of `robot`: `sigmas` strictly increasing from 0 to N, one finite
    /// point per sigma, N finite tips.
    pub fn new(robot: &Robot, sigmas: Vec<f64>, points: Vec<Vector3<f64>>, tips: Vec<Vector3<f64>>) -> Result<Self> {
        let n = robot.n_segments() as f64;
        let bad = |name: &str, expected: String, got: String| Error::InvalidArgument { name: name.into(), expected, got };
        if sigmas.len() < 2 || sigmas[0] != 0.0 || sigmas[sigmas.len() - 1] != n || sigmas.windows(2).any(|w| w[1] <= w[0]) {
            return Err(bad("plant.backbone sigmas", format!("increasing body coordinates from 0 to {n}"), format!("{} values", sigmas.len())));
        }
        if points.len() != sigmas.len() {
            return Err(bad("plant.backbone", format!("{} points (one per sigma)", sigmas.len()), points.len().to_string()));
        }
        if tips.len() != robot.n_segments() {
            return Err(bad("plant.tips", format!("{} points (one per segment)", robot.n_segments()), tips.len().to_string()));
        }
        if let Some(i) = points.iter().chain(&tips).position(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(bad("plant.backbone", "finite coordinates [m]".into(), format!("a non-finite point at index {i}")));
        }
        Ok(SampledBody { sigmas, points, tips })
    }
}

impl Backbone for SampledBody {
    fn point(&self, _robot: &Robot, sigma: f64) -> Vector3<f64> {
        let s = &self.sigmas;
        let k = s.partition_point(|&x| x <= sigma).clamp(1, s.len() - 1);
        let (a, b) = (s[k - 1], s[k]);
        let f = ((sigma - a) / (b - a)).clamp(0.0, 1.0);
        self.points[k - 1] + (self.points[k] - self.points[k - 1]) * f
    }
}

/// The true body of one tick.
#[derive(Debug, Clone)]
pub enum TrueBody {
    /// Constant-curvature arcs of the true tendon state (exact at every sigma).
    Arcs(Frames),
    /// A sampled centreline of a physical plant.
    Sampled(SampledBody),
}

impl Backbone for TrueBody {
    fn point(&self, robot: &Robot, sigma: f64) -> Vector3<f64> {
        match self {
            TrueBody::Arcs(f) => f.point(robot, sigma),
            TrueBody::Sampled(s) => s.point(robot, sigma),
        }
    }
}

impl TrueBody {
    /// End of every segment \[m\].
    pub fn tips(&self, robot: &Robot) -> Vec<Vector3<f64>> {
        match self {
            TrueBody::Arcs(f) => robot.tips_from(f),
            TrueBody::Sampled(s) => s.tips.clone(),
        }
    }

    /// The frames when the body is made of constant-curvature arcs.
    pub fn frames(&self) -> Option<&Frames> {
        match self {
            TrueBody::Arcs(f) => Some(f),
            TrueBody::Sampled(_) => None,
        }
    }

    /// Least clearance \[m\] of the body (grown by the body radius) to `spheres`: refined on the
    /// continuous arcs by the core's contact search, or (sampled body) the exact minimum of each
    /// sphere's distance along the centreline; +inf without spheres.
    pub fn sphere_clearance(&self, robot: &Robot, spheres: &[Sphere], sigmas: &[f64]) -> f64 {
        if spheres.is_empty() {
            return f64::INFINITY;
        }
        match self {
            TrueBody::Arcs(frames) => {
                let obs = Obstacles::from_spheres(spheres.to_vec());
                closest_contacts(robot, frames, &obs, sigmas, true).iter().map(|c| c.clearance).fold(f64::INFINITY, f64::min)
            }
            TrueBody::Sampled(s) => spheres.iter().map(|sp| min_along(robot, s, sigmas, |x| (x - sp.center).norm() - sp.radius)).fold(f64::INFINITY, f64::min),
        }
    }

    /// Least clearance \[m\] of the body to `shapes` (exact signed distances along the
    /// backbone); +inf without shapes.
    pub fn shapes_clearance(&self, robot: &Robot, shapes: &[Shape], sigmas: &[f64]) -> f64 {
        crate::shapes::shapes_clearance(robot, self, shapes, sigmas)
    }
}

/// Least of `dist(point(sigma)) - radius(sigma)` along a sampled body: the samples of `sigmas`
/// and the body's own, refined by golden-section search around the best one.
fn min_along(robot: &Robot, body: &SampledBody, sigmas: &[f64], dist: impl Fn(&Vector3<f64>) -> f64) -> f64 {
    let f = |s: f64| dist(&body.point(robot, s)) - robot.radius_at(s);
    let mut grid: Vec<f64> = sigmas.iter().chain(&body.sigmas).copied().collect();
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    golden_min(&grid, f)
}

/// Least value of `f` over the sorted `grid`, refined between the best sample's neighbours by
/// golden-section search (40 steps).
pub fn golden_min(grid: &[f64], f: impl Fn(f64) -> f64) -> f64 {
    let vals: Vec<f64> = grid.iter().map(|&s| f(s)).collect();
    let Some((k, &v)) = vals.iter().enumerate().min_by(|a, b| a.1.total_cmp(b.1)) else {
        return f64::INFINITY;
    };
    let (mut a, mut b) = (grid[k.saturating_sub(1)], grid[(k + 1).min(grid.len() - 1)]);
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let mut m = v;
    for _ in 0..40 {
        let (c, d) = (b - g * (b - a), a + g * (b - a));
        let (fc, fd) = (f(c), f(d));
        m = m.min(fc).min(fd);
        if fc < fd {
            b = d;
        } else {
            a = c;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_sampled_body_interpolates_between_its_samples_and_matches_the_arcs_at_them() {
        let robot = Robot::default_robot();
        let q = [0.003, -0.001, -0.002, 0.0, 0.002, -0.002, 0.001, 0.0, -0.001];
        let frames = robot.frames(&q, false);
        let sigmas = robot.backbone_sigmas(20);
        let points: Vec<_> = sigmas.iter().map(|&s| robot.position_at(&frames, s)).collect();
        let body = SampledBody::new(&robot, sigmas.clone(), points.clone(), robot.tips_from(&frames)).unwrap();
        for (s, p) in sigmas.iter().zip(&points) {
            assert!((body.point(&robot, *s) - p).norm() < 1e-15);
        }
        let mid = 0.5 * (sigmas[3] + sigmas[4]);
        assert!((body.point(&robot, mid) - 0.5 * (points[3] + points[4])).norm() < 1e-15);
        // the chord of an arc sampled 20 times per segment is within a few micrometres of it
        assert!((body.point(&robot, mid) - robot.position_at(&frames, mid)).norm() < 1e-4);
        let sphere = Sphere::new(Vector3::new(0.04, 0.0, 0.15), 0.02);
        let arcs = TrueBody::Arcs(frames).sphere_clearance(&robot, &[sphere], &sigmas);
        let sampled = TrueBody::Sampled(body).sphere_clearance(&robot, &[sphere], &sigmas);
        assert!((arcs - sampled).abs() < 1e-4, "{arcs} vs {sampled}");
    }

    #[test]
    fn a_sampled_body_with_bad_samples_is_refused_naming_the_part() {
        let robot = Robot::default_robot();
        let tips = vec![Vector3::zeros(); 3];
        let e = SampledBody::new(&robot, vec![0.0, 1.0], vec![Vector3::zeros(); 2], tips.clone()).unwrap_err();
        assert!(e.to_string().contains("sigmas"), "{e}");
        let e = SampledBody::new(&robot, vec![0.0, 3.0], vec![Vector3::new(f64::NAN, 0.0, 0.0), Vector3::zeros()], tips).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
    }
}
