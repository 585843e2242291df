//! Static obstacles beyond spheres: boxes (`[[boxes]]`), capsules (`[[capsules]]`: the points
//! within `radius` of a segment, e.g. a pipe or a rod) and planes (`[[planes]]`, a wall: the
//! half-space behind the plane is solid). Exact signed distances (the clearance metric) and closed
//! form ray casts (the depth camera). They are sensed only through the camera: the range-limited
//! obstacle sensor reports spheres.

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use continuum_nav_core::{Result, Robot};

use crate::body::{golden_min, Backbone};
use crate::scenario::checks::{check_pos, check_vec, scenario_err};

/// `[[boxes]]`: a box, rotated by `yaw` about the world z axis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    /// Centre \[m\].
    pub center: [f64; 3],
    /// Half the edge lengths along the box's own x, y, z \[m\].
    pub half_extents: [f64; 3],
    /// Rotation about the world z axis \[rad\].
    #[serde(default)]
    pub yaw: f64,
}

/// `[[planes]]`: a plane through `point`; the side `normal` points to is free, the other solid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlaneSpec {
    /// A point of the plane \[m\].
    pub point: [f64; 3],
    /// Direction into free space (any length but zero).
    pub normal: [f64; 3],
}

/// `[[capsules]]`: every point within `radius` of the segment from `a` to `b`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CapsuleSpec {
    /// One end of the axis \[m\].
    pub a: [f64; 3],
    /// The other end of the axis \[m\] (may equal `a`: a sphere).
    pub b: [f64; 3],
    /// Radius \[m\].
    pub radius: f64,
}

impl CapsuleSpec {
    /// Checks every value; the error names `capsules[i].key`.
    pub fn validate(&self, key: &str) -> Result<()> {
        check_vec(&format!("{key}.a"), &self.a)?;
        check_vec(&format!("{key}.b"), &self.b)?;
        check_pos(&format!("{key}.radius"), self.radius)
    }
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

impl BoxSpec {
    /// Checks every value; the error names `boxes[i].key`.
    pub fn validate(&self, key: &str) -> Result<()> {
        check_vec(&format!("{key}.center"), &self.center)?;
        for (k, &h) in self.half_extents.iter().enumerate() {
            check_pos(&format!("{key}.half_extents[{k}]"), h)?;
        }
        if !self.yaw.is_finite() {
            return Err(scenario_err(&format!("{key}.yaw"), "a finite angle", self.yaw));
        }
        Ok(())
    }

    /// World-from-box rotation.
    fn rotation(&self) -> Matrix3<f64> {
        let (s, c) = self.yaw.sin_cos();
        Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
    }
}

impl PlaneSpec {
    /// Checks every value; the error names `planes[i].key`.
    pub fn validate(&self, key: &str) -> Result<()> {
        check_vec(&format!("{key}.point"), &self.point)?;
        check_vec(&format!("{key}.normal"), &self.normal)?;
        if v3(self.normal).norm() < 1e-12 {
            return Err(scenario_err(&format!("{key}.normal"), "a non-zero vector", "zero"));
        }
        Ok(())
    }
}

/// A static obstacle shape in the form the queries use.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// Centre, world-from-box rotation, half extents.
    Box { center: Vector3<f64>, rot: Matrix3<f64>, half: Vector3<f64> },
    /// A point and the unit normal into free space.
    Plane { point: Vector3<f64>, normal: Vector3<f64> },
    /// Axis end points and radius.
    Capsule { a: Vector3<f64>, b: Vector3<f64>, radius: f64 },
}

impl From<&CapsuleSpec> for Shape {
    fn from(c: &CapsuleSpec) -> Self {
        Shape::Capsule { a: v3(c.a), b: v3(c.b), radius: c.radius }
    }
}

/// Nearest t >= 0 at which `origin + t dir` (|dir| = 1, origin outside) meets the sphere.
fn ray_sphere(origin: &Vector3<f64>, dir: &Vector3<f64>, center: &Vector3<f64>, r: f64) -> Option<f64> {
    let oc = origin - center;
    let b = oc.dot(dir);
    let h = b * b - (oc.norm_squared() - r * r);
    if h < 0.0 {
        return None;
    }
    let t = -b - h.sqrt();
    (t >= 0.0).then_some(t)
}

impl From<&BoxSpec> for Shape {
    fn from(b: &BoxSpec) -> Self {
        Shape::Box { center: v3(b.center), rot: b.rotation(), half: v3(b.half_extents) }
    }
}

impl From<&PlaneSpec> for Shape {
    fn from(p: &PlaneSpec) -> Self {
        Shape::Plane { point: v3(p.point), normal: v3(p.normal).normalize() }
    }
}

impl Shape {
    /// Exact signed distance from `x` to the surface \[m\]: positive outside, negative inside.
    pub fn signed_distance(&self, x: &Vector3<f64>) -> f64 {
        match self {
            Shape::Box { center, rot, half } => {
                let local = rot.transpose() * (x - center);
                let q = local.abs() - half;
                let outside = q.map(|v| v.max(0.0)).norm();
                outside + q.max().min(0.0)
            }
            Shape::Plane { point, normal } => normal.dot(&(x - point)),
            Shape::Capsule { a, b, radius } => {
                let ab = b - a;
                let l2 = ab.norm_squared();
                let t = if l2 > 0.0 { ((x - a).dot(&ab) / l2).clamp(0.0, 1.0) } else { 0.0 };
                (x - (a + ab * t)).norm() - radius
            }
        }
    }

    /// Nearest t >= 0 at which `origin + t dir` (|dir| = 1) meets the surface, if any; 0 when
    /// the origin is inside.
    pub fn ray(&self, origin: &Vector3<f64>, dir: &Vector3<f64>) -> Option<f64> {
        match self {
            Shape::Box { center, rot, half } => {
                let o = rot.transpose() * (origin - center);
                let d = rot.transpose() * dir;
                // Slabs: the ray is inside the box for t in [t_near, t_far].
                let (mut t_near, mut t_far) = (f64::NEG_INFINITY, f64::INFINITY);
                for k in 0..3 {
                    if d[k].abs() < 1e-300 {
                        if o[k].abs() > half[k] {
                            return None;
                        }
                    } else {
                        let (a, b) = ((-half[k] - o[k]) / d[k], (half[k] - o[k]) / d[k]);
                        t_near = t_near.max(a.min(b));
                        t_far = t_far.min(a.max(b));
                    }
                }
                if t_near > t_far || t_far < 0.0 {
                    None
                } else {
                    Some(t_near.max(0.0))
                }
            }
            Shape::Plane { point, normal } => {
                let h = normal.dot(&(origin - point));
                if h <= 0.0 {
                    return Some(0.0);
                }
                let dn = normal.dot(dir);
                (dn < 0.0).then(|| h / -dn)
            }
            Shape::Capsule { a, b, radius } => {
                if self.signed_distance(origin) <= 0.0 {
                    return Some(0.0);
                }
                // The capsule is the union of the finite cylinder and the two end spheres, and
                // the origin is outside all three: the first hit is the least of their first hits.
                let mut best = ray_sphere(origin, dir, a, *radius).into_iter().chain(ray_sphere(origin, dir, b, *radius)).fold(f64::INFINITY, f64::min);
                let ab = b - a;
                let l2 = ab.norm_squared();
                if l2 > 0.0 {
                    let (oa, bard) = (origin - a, ab.dot(dir));
                    let qa = l2 - bard * bard;
                    let qb = l2 * dir.dot(&oa) - ab.dot(&oa) * bard;
                    let qc = l2 * oa.norm_squared() - ab.dot(&oa).powi(2) - radius * radius * l2;
                    let h = qb * qb - qa * qc;
                    if qa > 1e-300 && h >= 0.0 {
                        let t = (-qb - h.sqrt()) / qa;
                        let y = ab.dot(&oa) + t * bard;
                        if t >= 0.0 && y > 0.0 && y < l2 {
                            best = best.min(t);
                        }
                    }
                }
                best.is_finite().then_some(best)
            }
        }
    }
}

/// The shapes of a scenario's `[[boxes]]`, `[[planes]]` and `[[capsules]]`.
pub fn shapes_of(boxes: &[BoxSpec], planes: &[PlaneSpec], capsules: &[CapsuleSpec]) -> Vec<Shape> {
    boxes.iter().map(Shape::from).chain(planes.iter().map(Shape::from)).chain(capsules.iter().map(Shape::from)).collect()
}

/// Least clearance \[m\] between the body (the backbone at `sigmas`, refined between the best
/// sample's neighbours by golden-section search, grown by the body radius) and `shapes`;
/// infinity without shapes. Per shape the distance is exact at every point it is evaluated at.
pub fn shapes_clearance<B: Backbone + ?Sized>(robot: &Robot, body: &B, shapes: &[Shape], sigmas: &[f64]) -> f64 {
    shapes.iter().map(|shape| golden_min(sigmas, |s| shape.signed_distance(&body.point(robot, s)) - robot.radius_at(s))).fold(f64::INFINITY, f64::min)
}
