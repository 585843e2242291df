//! One depth frame as the map takes it: a pinhole camera's pose and intrinsics and one range per
//! pixel, with the pixels that saw the robot's own body flagged.
//!
//! Convention: the camera's optical frame has x to the right of the image, y down, z along the
//! optical axis (REP-103 optical frame); `rotation` is that frame's orientation in the world, as a
//! unit quaternion `[w, x, y, z]` or as its three axes. Pixel (i, j) (column i, row j from the
//! top-left) looks along `z + x (i + 0.5 - cx) / fx + y (j + 0.5 - cy) / fy`, fx and fy the focal
//! lengths in pixels and (cx, cy) the principal point measured from the image's top-left corner
//! (the image centre unless set; a ROS `CameraInfo`'s `K` puts pixel centres at integers, so its
//! `cx` is ours less 0.5: [`Pinhole::from_intrinsics`] takes it as ROS gives it).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::error::{check_coordinates, invalid, num, Result};

/// A pinhole camera's pose and intrinsics.
#[derive(Debug, Clone, PartialEq)]
pub struct Pinhole {
    /// Optical centre \[m\].
    pub origin: Vector3<f64>,
    /// Image right, image down and optical axis in the world (orthonormal, right-handed).
    pub right: Vector3<f64>,
    pub down: Vector3<f64>,
    pub forward: Vector3<f64>,
    /// Focal length along the image's x \[px\].
    pub focal: f64,
    /// Focal length along the image's y \[px\] (`focal` for square pixels).
    pub focal_y: f64,
    /// Principal point from the image's top-left corner \[px\] (the centre unless set).
    pub cx: f64,
    pub cy: f64,
    pub width: usize,
    pub height: usize,
    /// Ranges beyond this are not measured \[m\].
    pub max_range: f64,
}

impl Pinhole {
    /// From the optical frame's orientation `q = [w, x, y, z]` (normalised here; a zero or
    /// non-finite quaternion is an error naming `orientation`).
    pub fn from_quaternion(origin: Vector3<f64>, q: [f64; 4], focal: f64, width: usize, height: usize, max_range: f64) -> Result<Self> {
        let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
        if !(n.is_finite() && n > 1e-9) {
            return Err(invalid("orientation", "a non-zero finite quaternion [w, x, y, z]", format!("{q:?}")));
        }
        let r = UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]));
        let m = r.to_rotation_matrix();
        Self::from_axes(origin, m.matrix().column(0).into(), m.matrix().column(1).into(), focal, width, height, max_range)
    }

    /// From the image's right and down directions (orthonormalised; forward = right x down).
    pub fn from_axes(origin: Vector3<f64>, right: Vector3<f64>, down: Vector3<f64>, focal: f64, width: usize, height: usize, max_range: f64) -> Result<Self> {
        check_coordinates("origin", origin.as_slice())?;
        if !(focal.is_finite() && focal > 0.0) {
            return Err(invalid("focal", "a positive focal length [px]", num(focal)));
        }
        if width == 0 || height == 0 {
            return Err(invalid("width", "a non-empty image", format!("{width} x {height}")));
        }
        if !(max_range.is_finite() && max_range > 0.0) {
            return Err(invalid("max_range", "a positive range [m]", num(max_range)));
        }
        let r = right.normalize();
        let d = down - r * r.dot(&down);
        if !(r.iter().all(|v| v.is_finite()) && d.norm() > 1e-9) {
            return Err(invalid("orientation", "image axes that are finite and not parallel", format!("{right:?}, {down:?}")));
        }
        let d = d.normalize();
        let (cx, cy) = (0.5 * width as f64, 0.5 * height as f64);
        Ok(Pinhole { origin, right: r, down: d, forward: r.cross(&d), focal, focal_y: focal, cx, cy, width, height, max_range })
    }

    /// From a calibrated camera as ROS describes it (`sensor_msgs/CameraInfo`: `K = [fx 0 cx; 0
    /// fy cy; 0 0 1]` with pixel centres at integer coordinates) and the optical frame's pose
    /// (`origin` \[m\], `q = [w, x, y, z]`). Errors name `fx`, `fy`, `cx` or `cy`.
    #[allow(clippy::too_many_arguments)]
    pub fn from_intrinsics(origin: Vector3<f64>, q: [f64; 4], fx: f64, fy: f64, cx: f64, cy: f64, width: usize, height: usize, max_range: f64) -> Result<Self> {
        let mut cam = Self::from_quaternion(origin, q, fx, width, height, max_range)?;
        if !(fy.is_finite() && fy > 0.0) {
            return Err(invalid("fy", "a positive focal length [px]", num(fy)));
        }
        // A principal point outside the image is a calibration that does not belong to it.
        for (name, c, n) in [("cx", cx, width), ("cy", cy, height)] {
            if !(c.is_finite() && c > -0.5 && c < n as f64 - 0.5) {
                return Err(invalid(name, format!("a principal point inside the image (-0.5, {}) [px]", n as f64 - 0.5), num(c)));
            }
        }
        cam.focal_y = fy;
        cam.cx = cx + 0.5;
        cam.cy = cy + 0.5;
        Ok(cam)
    }

    /// The optical frame's orientation as `[w, x, y, z]`.
    pub fn quaternion(&self) -> [f64; 4] {
        let m = nalgebra::Matrix3::from_columns(&[self.right, self.down, self.forward]);
        let q = UnitQuaternion::from_matrix(&m);
        [q.w, q.i, q.j, q.k]
    }

    /// Unit ray of pixel `k` (row-major).
    pub fn ray(&self, k: usize) -> Vector3<f64> {
        let (i, j) = (k % self.width, k / self.width);
        let x = (i as f64 + 0.5 - self.cx) / self.focal;
        let y = (j as f64 + 0.5 - self.cy) / self.focal_y;
        (self.forward + self.right * x + self.down * y).normalize()
    }

    /// Every pixel's unit ray, row-major.
    pub fn rays(&self) -> Vec<Vector3<f64>> {
        (0..self.width * self.height).map(|k| self.ray(k)).collect()
    }

    /// The pixel `p` projects into and its distance from the optical centre \[m\]; None behind the
    /// camera or outside the image.
    #[inline]
    pub fn project(&self, p: &Vector3<f64>) -> Option<(usize, f64)> {
        let c = p - self.origin;
        let z = c.dot(&self.forward);
        if z <= 1e-9 {
            return None;
        }
        let u = c.dot(&self.right) / z * self.focal + self.cx;
        let v = c.dot(&self.down) / z * self.focal_y + self.cy;
        if !(u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64) {
            return None;
        }
        Some((v as usize * self.width + u as usize, c.norm()))
    }
}

/// Every pixel's unit ray of one camera, kept while the camera stays the same: a fixed camera's
/// rays are the same every frame, and each costs a square root and three divisions, asked for
/// every surface pixel twice a frame (clusters, then the points written). The same
/// [`Pinhole::ray`], so the same values.
#[derive(Debug, Clone, Default)]
pub(crate) struct RayCache {
    camera: Option<Pinhole>,
    rays: Vec<Vector3<f64>>,
}

impl RayCache {
    /// The rays of `camera`, row-major (recomputed when it differs from the last one's).
    pub(crate) fn rays(&mut self, camera: &Pinhole) -> &[Vector3<f64>] {
        if self.camera.as_ref() != Some(camera) {
            self.rays.clear();
            self.rays.extend((0..camera.width * camera.height).map(|k| camera.ray(k)));
            self.camera = Some(camera.clone());
        }
        &self.rays
    }
}

/// What one pixel measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Pixel {
    /// No reading (dropout): nothing is learnt along this ray.
    Missing,
    /// Nothing within the camera's range: the ray is free up to `max_range`.
    Nothing,
    /// A surface at this range \[m\].
    Surface(f64),
    /// The robot's own body at this range \[m\]: free up to it, unknown behind it.
    Body(f64),
}

/// One depth frame.
#[derive(Debug, Clone)]
pub struct DepthFrame {
    pub camera: Pinhole,
    /// One entry per pixel, row-major from the top-left.
    pub pixels: Vec<Pixel>,
}

impl DepthFrame {
    /// A frame of `camera` (pixels of the camera's size, finite non-negative ranges).
    pub fn new(camera: Pinhole, pixels: Vec<Pixel>) -> Result<Self> {
        if pixels.len() != camera.width * camera.height {
            return Err(invalid("pixels", format!("{} x {} pixels", camera.width, camera.height), pixels.len()));
        }
        if let Some(k) = pixels.iter().position(|p| matches!(p, Pixel::Surface(r) | Pixel::Body(r) if !(r.is_finite() && *r >= 0.0))) {
            return Err(invalid("pixels", "finite non-negative ranges [m]", format!("pixel {k}: {:?}", pixels[k])));
        }
        Ok(DepthFrame { camera, pixels })
    }

    /// A frame from a depth image as cameras give it: `depth` (width x height, row-major) holds
    /// each pixel's depth along the optical axis \[m\] (REP 118: NaN, 0 and -inf are no
    /// reading, +inf nothing within range), converted to the range along the pixel's ray. A
    /// reading whose point lies within `grow` \[m\] of a ball of `body` is the robot's own
    /// (the self-filter: free up to it, unknown behind it); one beyond `max_range` is nothing.
    /// Errors name `depth` (its size, a finite negative depth) or `grow`.
    pub fn from_depth(camera: Pinhole, depth: &[f64], body: &[super::BodyBall], grow: f64) -> Result<Self> {
        if depth.len() != camera.width * camera.height {
            return Err(invalid("depth", format!("{} x {} depths", camera.height, camera.width), depth.len()));
        }
        if !(grow.is_finite() && grow >= 0.0) {
            return Err(invalid("grow", "a non-negative distance [m]", num(grow)));
        }
        if let Some(k) = depth.iter().position(|z| z.is_finite() && *z < 0.0) {
            return Err(invalid("depth", "depths >= 0 [m] (NaN, 0, -inf: no reading; +inf: nothing)", format!("pixel {k}: {}", num(depth[k]))));
        }
        let pixels = depth
            .iter()
            .enumerate()
            .map(|(k, &z)| {
                if z.is_nan() || z <= 0.0 {
                    return Pixel::Missing;
                }
                if z == f64::INFINITY {
                    return Pixel::Nothing;
                }
                let ray = camera.ray(k);
                let r = z / ray.dot(&camera.forward);
                if r > camera.max_range {
                    return Pixel::Nothing;
                }
                let p = camera.origin + ray * r;
                if body.iter().any(|b| (p - b.center).norm() <= b.radius + grow) {
                    Pixel::Body(r)
                } else {
                    Pixel::Surface(r)
                }
            })
            .collect();
        DepthFrame::new(camera, pixels)
    }

    /// `out[k]`: the least [`DepthFrame::free_to`] over pixel k's 3x3 neighbourhood (`rows`:
    /// scratch, kept by the caller so that no frame allocates).
    pub fn min_free(&self, rows: &mut Vec<f64>, out: &mut Vec<f64>) {
        let (w, h) = (self.camera.width, self.camera.height);
        // Rows, then columns (separable). Each pixel's free range once into `out` (then the row
        // pass into `rows`, the column pass back into `out`): both are plain minima over slices.
        out.clear();
        if w == 0 || h == 0 {
            return;
        }
        out.extend(self.pixels.iter().map(|&px| self.free_of(px)));
        rows.clear();
        rows.resize(w * h, 0.0);
        for (row, free) in rows.chunks_exact_mut(w).zip(out.chunks_exact(w)) {
            let last = w - 1;
            row[0] = free[0].min(free[if w > 1 { 1 } else { 0 }]);
            for i in 1..last {
                row[i] = free[i - 1].min(free[i]).min(free[i + 1]);
            }
            if last > 0 {
                row[last] = free[last - 1].min(free[last]);
            }
        }
        for j in 0..h {
            let (up, down) = (j.saturating_sub(1), (j + 1).min(h - 1));
            let (ru, rm, rd) = (&rows[up * w..][..w], &rows[j * w..][..w], &rows[down * w..][..w]);
            for (o, ((u, m), d)) in out[j * w..][..w].iter_mut().zip(ru.iter().zip(rm).zip(rd)) {
                *o = u.min(*m).min(*d);
            }
        }
    }

    #[inline]
    fn free_of(&self, px: Pixel) -> f64 {
        match px {
            Pixel::Missing => 0.0,
            Pixel::Nothing => self.camera.max_range,
            Pixel::Surface(r) | Pixel::Body(r) => r,
        }
    }

    /// Range up to which pixel `k`'s ray is known free \[m\] (0 for a missing reading).
    #[inline]
    pub fn free_to(&self, k: usize) -> f64 {
        self.free_of(self.pixels[k])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_pixel_ray_projects_back_into_its_pixel() {
        let cam = Pinhole::from_quaternion(Vector3::new(0.3, 0.1, 0.2), [0.3, -0.6, 0.2, 0.7], 117.0, 16, 12, 1.0).unwrap();
        for k in 0..16 * 12 {
            let p = cam.origin + cam.ray(k) * 0.25;
            let (kk, d) = cam.project(&p).unwrap();
            assert_eq!(kk, k);
            assert!((d - 0.25).abs() < 1e-12);
        }
        assert!(cam.project(&(cam.origin - cam.forward)).is_none());
        let q = cam.quaternion();
        let back = Pinhole::from_quaternion(cam.origin, q, 117.0, 16, 12, 1.0).unwrap();
        assert!((back.forward - cam.forward).norm() < 1e-12 && (back.right - cam.right).norm() < 1e-12);
    }

    #[test]
    fn intrinsics_as_ros_gives_them_project_back_and_depths_become_ranges() {
        let origin = Vector3::new(0.3, 0.1, 0.2);
        let cam = Pinhole::from_intrinsics(origin, [0.3, -0.6, 0.2, 0.7], 117.0, 121.0, 9.2, 5.1, 16, 12, 1.0).unwrap();
        // pixel (i, j)'s centre sits at u = i, v = j in ROS's convention: a point on its ray
        // projects with u = fx X/Z + cx there
        for k in 0..16 * 12 {
            let p = origin + cam.ray(k) * 0.25;
            assert_eq!(cam.project(&p).unwrap().0, k);
            let c = p - origin;
            let (z, x, y) = (c.dot(&cam.forward), c.dot(&cam.right), c.dot(&cam.down));
            assert!((117.0 * x / z + 9.2 - (k % 16) as f64).abs() < 1e-9 && (121.0 * y / z + 5.1 - (k / 16) as f64).abs() < 1e-9);
        }
        // a flat wall 0.4 m along the axis: every depth 0.4, every range reaches the wall
        let mut depth = vec![0.4; 16 * 12];
        depth[0] = f64::NAN;
        depth[1] = f64::INFINITY;
        depth[2] = 0.0;
        depth[3] = 2.0;
        let body = [crate::map::BodyBall { center: origin + cam.ray(5) * 0.4, radius: 0.001 }];
        let f = DepthFrame::from_depth(cam.clone(), &depth, &body, 0.001).unwrap();
        assert_eq!(&f.pixels[..4], &[Pixel::Missing, Pixel::Nothing, Pixel::Missing, Pixel::Nothing]);
        assert!(matches!(f.pixels[5], Pixel::Body(_)));
        for k in 6..16 * 12 {
            let Pixel::Surface(r) = f.pixels[k] else { panic!("pixel {k}: {:?}", f.pixels[k]) };
            assert!(((cam.ray(k) * r).dot(&cam.forward) - 0.4).abs() < 1e-12);
        }
        let e = DepthFrame::from_depth(cam.clone(), &[0.4; 5], &[], 0.0).unwrap_err();
        assert!(e.to_string().starts_with("depth: expected"), "{e}");
        let e = DepthFrame::from_depth(cam.clone(), &[-0.1; 192], &[], 0.0).unwrap_err();
        assert!(e.to_string().starts_with("depth: expected"), "{e}");
        let e = Pinhole::from_intrinsics(origin, [1.0, 0.0, 0.0, 0.0], 100.0, 100.0, 40.0, 5.0, 16, 12, 1.0).unwrap_err();
        assert!(e.to_string().starts_with("cx: expected"), "{e}");
        let e = Pinhole::from_intrinsics(origin, [1.0, 0.0, 0.0, 0.0], 100.0, f64::NAN, 4.0, 5.0, 16, 12, 1.0).unwrap_err();
        assert!(e.to_string().starts_with("fy: expected"), "{e}");
    }

    #[test]
    fn the_3x3_minimum_is_that_of_each_neighbourhood() {
        for (w, h) in [(7, 5), (1, 4), (5, 1), (1, 1)] {
            let cam = Pinhole::from_quaternion(Vector3::zeros(), [1.0, 0.0, 0.0, 0.0], 10.0, w, h, 1.0).unwrap();
            let pixels = (0..w * h)
                .map(|k| match (k * 7) % 5 {
                    0 => Pixel::Missing,
                    1 => Pixel::Nothing,
                    2 => Pixel::Body(0.1 + 0.01 * k as f64),
                    _ => Pixel::Surface(0.9 - 0.02 * k as f64),
                })
                .collect();
            let f = DepthFrame::new(cam, pixels).unwrap();
            let (mut rows, mut out) = (vec![7.0; 3], Vec::new());
            f.min_free(&mut rows, &mut out);
            for j in 0..h {
                for i in 0..w {
                    let mut m = f64::INFINITY;
                    for jj in j.saturating_sub(1)..=(j + 1).min(h - 1) {
                        for ii in i.saturating_sub(1)..=(i + 1).min(w - 1) {
                            m = m.min(f.free_to(jj * w + ii));
                        }
                    }
                    assert_eq!(out[j * w + i], m, "{w} x {h}, pixel ({i}, {j})");
                }
            }
        }
    }

    #[test]
    fn bad_frames_name_their_argument() {
        let e = Pinhole::from_quaternion(Vector3::zeros(), [0.0; 4], 100.0, 4, 4, 1.0).unwrap_err();
        assert!(e.to_string().starts_with("orientation: expected"), "{e}");
        let cam = Pinhole::from_quaternion(Vector3::zeros(), [1.0, 0.0, 0.0, 0.0], 100.0, 2, 2, 1.0).unwrap();
        let e = DepthFrame::new(cam.clone(), vec![Pixel::Nothing; 3]).unwrap_err();
        assert!(e.to_string().starts_with("pixels: expected"), "{e}");
        let e = DepthFrame::new(cam, vec![Pixel::Surface(f64::NAN); 4]).unwrap_err();
        assert!(e.to_string().starts_with("pixels: expected"), "{e}");
    }
}
