//! Simulated depth camera (`[sensor.camera]`): a fixed pinhole camera casting one ray per pixel
//! against the scene's spheres and the robot's own body. The navigator gets only the visible
//! surface, as a point cloud: what lies behind a nearer sphere, or behind the robot's tube, is not
//! seen (and reappears as things move).
//!
//! Geometry per tick: the robot's backbone, sampled at [`CameraSpec::body_samples`] points per
//! segment with [`Robot::position_at`], is a chain of capsules of the body radius; each ray is
//! intersected in closed form with every sphere and, when it hits one, with the capsules (a ray
//! that hits nothing cannot be masked, so the body costs only where there is something to see).

use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

use continuum_nav_core::error::num;
use continuum_nav_core::map::{DepthFrame, Pinhole, Pixel};
use continuum_nav_core::obstacles::{Obstacles, PointCloud, Sphere};
use continuum_nav_core::{Result, Robot};

use crate::body::Backbone;
use crate::scenario::checks::{check_nonneg, check_pos, check_prob, check_vec, scenario_err};
use crate::shapes::Shape;
use crate::tiles::{TileLists, Tiles};

/// Most pixels of a camera (bounds the per-tick work and allocation).
pub const MAX_PIXELS: usize = 1 << 22;

/// `[sensor.camera]`: a depth camera fixed in the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraSpec {
    /// Optical centre \[m\].
    pub position: [f64; 3],
    /// A point on the optical axis \[m\].
    pub look_at: [f64; 3],
    /// World direction that appears up in the image (not parallel to the optical axis).
    pub up: [f64; 3],
    /// Image columns.
    pub width: usize,
    /// Image rows.
    pub height: usize,
    /// Horizontal field of view \[rad\], in (0, pi); square pixels.
    pub horizontal_fov: f64,
    /// Nearest range measured along a ray \[m\]; a nearer surface gives no point (and still
    /// occludes).
    pub min_range: f64,
    /// Farthest range measured along a ray \[m\].
    pub max_range: f64,
    /// Standard deviation of the range error along each ray \[m\].
    pub noise: f64,
    /// Probability that a pixel gives no reading.
    pub dropout: f64,
    /// Capsules per segment of the robot's body used to mask it out.
    pub body_samples: usize,
    /// The stated bound on how far any obstacle extends behind the surface the camera sees, along
    /// the view ray \[m\] (at least the largest obstacle's depth, its diameter for a sphere); 0:
    /// off. The unseen side is then not free: every [`SHADOW_STRIDE`]-th pixel in each image
    /// direction adds points behind its surface point, every `depth_bound / SHADOW_STEPS` up to
    /// `depth_bound` (docs/safety.md, item 7).
    pub depth_bound: f64,
    /// Orientation of the camera's optical frame (x right, y down, z along the optical axis) as a
    /// unit quaternion `[w, x, y, z]`; when given it replaces `look_at` and `up`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub orientation: Option<[f64; 4]>,
}

impl Default for CameraSpec {
    fn default() -> Self {
        CameraSpec {
            position: [0.4, 0.0, 0.15],
            look_at: [0.0, 0.0, 0.15],
            up: [0.0, 0.0, 1.0],
            width: 160,
            height: 120,
            horizontal_fov: 1.0,
            min_range: 0.02,
            max_range: 1.0,
            noise: 0.0,
            dropout: 0.0,
            body_samples: 10,
            depth_bound: 0.0,
            orientation: None,
        }
    }
}

impl CameraSpec {
    /// Checks every value; the error names the key path (`sensor.camera.width`).
    pub fn validate(&self) -> Result<()> {
        self.validate_at("sensor.camera")
    }

    /// [`CameraSpec::validate`] with the error's key under `table` (`sensor.cameras[1]`).
    pub fn validate_at(&self, table: &str) -> Result<()> {
        let key = |k: &str| format!("{table}.{k}");
        check_vec(&key("position"), &self.position)?;
        check_vec(&key("look_at"), &self.look_at)?;
        check_vec(&key("up"), &self.up)?;
        for (k, v) in [("width", self.width), ("height", self.height)] {
            if !(1..=4096).contains(&v) {
                return Err(scenario_err(&key(k), "a pixel count in [1, 4096]", v));
            }
        }
        if self.width * self.height > MAX_PIXELS {
            return Err(scenario_err(&key("height"), &format!("width * height at most {MAX_PIXELS}"), self.width * self.height));
        }
        let fov = self.horizontal_fov;
        if !(fov.is_finite() && fov > 0.0 && fov < std::f64::consts::PI) {
            return Err(scenario_err(&key("horizontal_fov"), "an angle in (0, pi) rad", num(fov)));
        }
        check_nonneg(&key("min_range"), self.min_range)?;
        check_pos(&key("max_range"), self.max_range)?;
        if self.max_range <= self.min_range {
            return Err(scenario_err(&key("max_range"), &format!("more than min_range = {}", num(self.min_range)), num(self.max_range)));
        }
        check_nonneg(&key("noise"), self.noise)?;
        check_prob(&key("dropout"), self.dropout)?;
        check_nonneg(&key("depth_bound"), self.depth_bound)?;
        if self.depth_bound > 1.0 {
            return Err(scenario_err(&key("depth_bound"), "at most 1 m", num(self.depth_bound)));
        }
        if !(1..=100).contains(&self.body_samples) {
            return Err(scenario_err(&key("body_samples"), "a count in [1, 100]", self.body_samples));
        }
        if let Some(q) = self.orientation {
            let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !(q.iter().all(|v| v.is_finite()) && (n - 1.0).abs() < 1e-3) {
                return Err(scenario_err(&key("orientation"), "a unit quaternion [w, x, y, z]", format!("{q:?}")));
            }
            return Ok(());
        }
        let forward = v3(self.look_at) - v3(self.position);
        if forward.norm() < 1e-9 {
            return Err(scenario_err(&key("look_at"), "a point other than position", "position"));
        }
        let up = v3(self.up);
        if up.norm() < 1e-12 || forward.normalize().cross(&up.normalize()).norm() < 1e-6 {
            return Err(scenario_err(&key("up"), "a direction not parallel to look_at - position", format!("{:?}", self.up)));
        }
        Ok(())
    }
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// Pixels between two that cast a shadow of points behind their surface, in each image direction.
pub const SHADOW_STRIDE: usize = 2;
/// Points of each shadow ray behind its surface point.
pub const SHADOW_STEPS: usize = 8;

/// A capsule of the body: the segment `a + t (b - a)`, t in [0, 1], grown by `radius`; with its
/// bounding sphere for a quick rejection.
#[derive(Debug, Clone, Copy)]
struct Capsule {
    a: Vector3<f64>,
    b: Vector3<f64>,
    radius: f64,
    center: Vector3<f64>,
    bound: f64,
}

/// Nearest ray parameter t >= 0 at which `origin + t dir` (|dir| = 1) meets the sphere (the far
/// root when the origin is inside it), if any.
pub fn ray_sphere(origin: &Vector3<f64>, dir: &Vector3<f64>, center: &Vector3<f64>, radius: f64) -> Option<f64> {
    let oc = origin - center;
    hit_sphere(dir, &oc, oc.norm_squared() - radius * radius)
}

/// [`ray_sphere`] with `oc = origin - center` and `c = |oc|^2 - r^2` precomputed per tick.
#[inline]
fn hit_sphere(dir: &Vector3<f64>, oc: &Vector3<f64>, c: f64) -> Option<f64> {
    let b = dir.dot(oc);
    let disc = b * b - c;
    if disc < 0.0 {
        return None;
    }
    let s = disc.sqrt();
    // Stable near root: t1 t2 = c, so t1 = c / (-b + s) when b < 0.
    let (t1, t2) = if b < 0.0 { (c / (-b + s), -b + s) } else { (-b - s, -b + s) };
    // t1 t2 = c: outside (c > 0) both roots share a sign; inside (c < 0) the surface is met on
    // the way out, at t2.
    if t1 >= 0.0 {
        Some(t1)
    } else if t2 >= 0.0 {
        Some(t2)
    } else {
        None
    }
}

/// Where the ray enters the (bounding) sphere: 0 when the origin is inside it. For culling.
#[inline]
fn enter_sphere(dir: &Vector3<f64>, oc: &Vector3<f64>, c: f64) -> Option<f64> {
    if c <= 0.0 {
        Some(0.0)
    } else {
        hit_sphere(dir, oc, c)
    }
}

/// Nearest t >= 0 at which the ray meets the capsule (0 when the origin is inside it), if any.
fn ray_capsule(origin: &Vector3<f64>, dir: &Vector3<f64>, cap: &Capsule) -> Option<f64> {
    let ba = cap.b - cap.a;
    let oa = origin - cap.a;
    let baba = ba.norm_squared();
    let r2 = cap.radius * cap.radius;
    // Origin inside: everything is hidden.
    let t0 = if baba > 0.0 { (oa.dot(&ba) / baba).clamp(0.0, 1.0) } else { 0.0 };
    if (oa - ba * t0).norm_squared() <= r2 {
        return Some(0.0);
    }
    let mut best = f64::INFINITY;
    if baba > 0.0 {
        // Infinite cylinder about the axis, kept where the foot lies within the segment.
        let bard = ba.dot(dir);
        let baoa = ba.dot(&oa);
        let rdoa = dir.dot(&oa);
        let oaoa = oa.norm_squared();
        let a = baba - bard * bard;
        let b = baba * rdoa - baoa * bard;
        let c = baba * oaoa - baoa * baoa - r2 * baba;
        let h = b * b - a * c;
        if a > 0.0 && h >= 0.0 {
            let t = (-b - h.sqrt()) / a;
            let y = baoa + t * bard;
            if t >= 0.0 && y > 0.0 && y < baba {
                best = t;
            }
        }
    }
    // End caps (spheres at a and b).
    for p in [&cap.a, &cap.b] {
        let oc = origin - p;
        if let Some(t) = hit_sphere(dir, &oc, oc.norm_squared() - r2) {
            best = best.min(t);
        }
    }
    best.is_finite().then_some(best)
}

/// The depth camera, with its ray directions computed once.
#[derive(Debug, Clone)]
pub struct DepthCamera {
    pub spec: CameraSpec,
    pinhole: Pinhole,
    origin: Vector3<f64>,
    /// Unit ray per pixel, row-major (row 0 at the top of the image).
    dirs: Vec<Vector3<f64>>,
    /// Cones of the pixel tiles (culling the spheres and capsules per tile).
    tiles: Tiles,
    sigmas: Vec<f64>,
}

impl DepthCamera {
    /// The camera of a validated `spec` on `robot`.
    pub fn new(robot: &Robot, spec: &CameraSpec) -> Result<Self> {
        spec.validate()?;
        Self::build(robot, spec)
    }

    /// [`DepthCamera::new`] of a spec validated by the caller (under its own key).
    pub fn build(robot: &Robot, spec: &CameraSpec) -> Result<Self> {
        let origin = v3(spec.position);
        let (w, h) = (spec.width, spec.height);
        let focal = 0.5 * w as f64 / (0.5 * spec.horizontal_fov).tan();
        let (forward, right, up) = match spec.orientation {
            Some(q) => {
                let p = Pinhole::from_quaternion(origin, q, focal, w, h, spec.max_range)?;
                (p.forward, p.right, -p.down)
            }
            None => {
                let forward = (v3(spec.look_at) - origin).normalize();
                let right = forward.cross(&v3(spec.up)).normalize();
                (forward, right, right.cross(&forward))
            }
        };
        let mut dirs = Vec::with_capacity(w * h);
        for j in 0..h {
            let y = (0.5 * h as f64 - (j as f64 + 0.5)) / focal;
            for i in 0..w {
                let x = (i as f64 + 0.5 - 0.5 * w as f64) / focal;
                dirs.push((forward + right * x + up * y).normalize());
            }
        }
        let pinhole = Pinhole::from_axes(origin, right, -up, focal, w, h, spec.max_range)?;
        let tiles = Tiles::new(&dirs, w, h);
        Ok(DepthCamera { spec: spec.clone(), pinhole, origin, dirs, tiles, sigmas: robot.backbone_sigmas(spec.body_samples) })
    }

    /// The camera's pose and intrinsics as the map takes them.
    pub fn pinhole(&self) -> &Pinhole {
        &self.pinhole
    }

    /// Unit ray of every pixel, row-major from the top-left.
    pub fn directions(&self) -> &[Vector3<f64>] {
        &self.dirs
    }

    /// Optical centre \[m\].
    pub fn origin(&self) -> Vector3<f64> {
        self.origin
    }

    /// Range along each pixel's ray to the nearest surface it sees (spheres, shapes and the
    /// robot's body), NaN where it sees nothing, the body, or a surface outside the range limits; no noise
    /// and no dropout. Row-major, `width * height` values \[m\].
    pub fn ranges<B: Backbone + ?Sized>(&self, robot: &Robot, body: &B, spheres: &[Sphere], shapes: &[Shape]) -> Vec<f64> {
        let mut out = vec![f64::NAN; self.dirs.len()];
        self.cast(robot, body, spheres, shapes, |k, t| out[k] = t);
        out
    }

    /// Calls `hit(pixel, range)` for every pixel whose nearest surface is an obstacle within the
    /// range limits and not behind the robot's body.
    fn cast<B: Backbone + ?Sized>(&self, robot: &Robot, body: &B, spheres: &[Sphere], shapes: &[Shape], mut hit: impl FnMut(usize, f64)) {
        self.classify(robot, body, spheres, shapes, false, |k, px| {
            if let Pixel::Surface(t) = px {
                hit(k, t)
            }
        });
    }

    /// Calls `px(pixel, what it measured)` for every pixel that sees an obstacle (a
    /// [`Pixel::Surface`]); with `all`, for every other pixel too: the body ([`Pixel::Body`]),
    /// nothing within range ([`Pixel::Nothing`]) or a surface nearer than `min_range`
    /// ([`Pixel::Missing`]). No noise, no dropout.
    fn classify<B: Backbone + ?Sized>(&self, robot: &Robot, body: &B, spheres: &[Sphere], shapes: &[Shape], all: bool, mut px: impl FnMut(usize, Pixel)) {
        let o = self.origin;
        let pre: Vec<(Vector3<f64>, f64)> = spheres
            .iter()
            .map(|s| {
                let oc = o - s.center;
                (oc, oc.norm_squared() - s.radius * s.radius)
            })
            .collect();
        let joints: Vec<(Vector3<f64>, f64)> = self.sigmas.iter().map(|&s| (body.point(robot, s), robot.radius_at(s))).collect();
        let capsules: Vec<Capsule> = joints
            .windows(2)
            .map(|w| {
                let (a, b) = (w[0].0, w[1].0);
                let radius = w[0].1.max(w[1].1);
                Capsule { a, b, radius, center: 0.5 * (a + b), bound: 0.5 * (b - a).norm() + radius }
            })
            .collect();
        // One sphere around the whole body: most rays that see something pass far from it.
        let body_center = joints.iter().map(|j| j.0).sum::<Vector3<f64>>() / joints.len().max(1) as f64;
        let body_bound = capsules.iter().map(|c| (c.center - body_center).norm() + c.bound).fold(0.0, f64::max);
        let body_oc = o - body_center;
        let body_c = body_oc.norm_squared() - body_bound * body_bound;
        // Per tile, the spheres and capsules its rays may meet (the body's only where its
        // bounding ball may be met): the others miss every ray of the tile.
        let tiles = &self.tiles;
        let near_spheres = TileLists::build(tiles, &spheres.iter().map(|s| (s.center - o, s.radius)).collect::<Vec<_>>(), |_| true);
        let near_caps = TileLists::build(tiles, &capsules.iter().map(|c| (c.center - o, c.bound)).collect::<Vec<_>>(), |t| {
            tiles.may_meet(t, &(body_center - o), body_bound)
        });
        let (lo, hi) = (self.spec.min_range, self.spec.max_range);
        // Nearest range at which ray d meets the body, when nearer than t.
        let body_at = |d: &Vector3<f64>, t: f64, caps: &[u32]| -> Option<f64> {
            // No capsule of the tile: no ray of it meets the body.
            if caps.is_empty() || !enter_sphere(d, &body_oc, body_c).is_some_and(|tb| tb <= t) {
                return None;
            }
            let mut best = f64::INFINITY;
            for cap in caps.iter().map(|&c| &capsules[c as usize]) {
                let oc = o - cap.center;
                if let Some(tb) = enter_sphere(d, &oc, oc.norm_squared() - cap.bound * cap.bound) {
                    if tb <= t.min(best) {
                        if let Some(tc) = ray_capsule(&o, d, cap) {
                            best = best.min(tc);
                        }
                    }
                }
            }
            (best <= t).then_some(best)
        };
        let width = self.spec.width;
        for (k, d) in self.dirs.iter().enumerate() {
            let tile = tiles.at(k % width, k / width);
            let caps = near_caps.get(tile);
            let mut t = f64::INFINITY;
            for (oc, c) in near_spheres.get(tile).iter().map(|&i| &pre[i as usize]) {
                if let Some(ts) = hit_sphere(d, oc, *c) {
                    t = t.min(ts);
                }
            }
            for shape in shapes {
                if let Some(ts) = shape.ray(&o, d) {
                    t = t.min(ts);
                }
            }
            if t > hi || t < lo {
                if all {
                    px(
                        k,
                        match body_at(d, t.min(hi), caps) {
                            Some(tb) if tb >= lo => Pixel::Body(tb),
                            Some(_) => Pixel::Missing,
                            None if t < lo => Pixel::Missing,
                            None => Pixel::Nothing,
                        },
                    );
                }
                continue;
            }
            // The body in front of the sphere hides it.
            match body_at(d, t, caps) {
                None => px(k, Pixel::Surface(t)),
                Some(tb) if all => px(k, if tb >= lo { Pixel::Body(tb) } else { Pixel::Missing }),
                Some(_) => {}
            }
        }
    }

    /// One depth frame for the map: every pixel classified (obstacle surface, the robot's body,
    /// nothing within range, or no reading), with the same range noise and dropout as
    /// [`DepthCamera::sense`] on the surfaces.
    pub fn frame<B: Backbone + ?Sized>(&self, robot: &Robot, body: &B, spheres: &[Sphere], shapes: &[Shape], rng: &mut ChaCha8Rng) -> Result<DepthFrame> {
        let (sigma, drop) = (self.spec.noise, self.spec.dropout);
        let mut pixels = vec![Pixel::Missing; self.dirs.len()];
        self.classify(robot, body, spheres, shapes, true, |k, p| {
            pixels[k] = match p {
                Pixel::Surface(_) | Pixel::Body(_) if drop > 0.0 && rng.random::<f64>() < drop => Pixel::Missing,
                Pixel::Surface(t) if sigma > 0.0 => {
                    let e: f64 = StandardNormal.sample(rng);
                    Pixel::Surface((t + sigma * e).max(0.0))
                }
                other => other,
            };
        });
        DepthFrame::new(self.pinhole.clone(), pixels)
    }

    /// What the camera sees of `spheres` and `shapes` from the true `body`: one
    /// point per pixel that sees a sphere, moved along its ray by the range noise, less the
    /// dropped pixels; down-sampled on `voxel` \[m\] when positive. Points only, no spheres.
    pub fn sense<B: Backbone + ?Sized>(
        &self,
        robot: &Robot,
        body: &B,
        spheres: &[Sphere],
        shapes: &[Shape],
        voxel: f64,
        rng: &mut ChaCha8Rng,
    ) -> Result<Obstacles> {
        let (sigma, drop) = (self.spec.noise, self.spec.dropout);
        let mut points = Vec::new();
        let o = self.origin;
        let (depth, width) = (self.spec.depth_bound, self.spec.width);
        self.cast(robot, body, spheres, shapes, |k, t| {
            // Variates are drawn only for pixels that see something, in pixel order: the same
            // scene and seed give the same cloud.
            if drop > 0.0 && rng.random::<f64>() < drop {
                return;
            }
            let r = if sigma > 0.0 {
                let e: f64 = StandardNormal.sample(rng);
                t + sigma * e
            } else {
                t
            };
            points.push(o + self.dirs[k] * r.max(0.0));
            if depth > 0.0 && (k % width).is_multiple_of(SHADOW_STRIDE) && (k / width).is_multiple_of(SHADOW_STRIDE) {
                let step = depth / SHADOW_STEPS as f64;
                points.extend((1..=SHADOW_STEPS).map(|j| o + self.dirs[k] * (r.max(0.0) + step * j as f64)));
            }
        });
        let mut seen = Obstacles::default();
        if !points.is_empty() {
            seen.points = if voxel > 0.0 { PointCloud::downsampled(points, voxel)? } else { PointCloud::new(points) };
        }
        Ok(seen)
    }
}
