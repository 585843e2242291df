//! One depth frame as the map takes it: a pinhole camera's pose and intrinsics and one range per
//! pixel, with the pixels that saw the robot's own body flagged.
//!
//! Convention: the camera's optical frame has x to the right of the image, y down, z along the
//! optical axis (REP-103 optical frame); `rotation` is that frame's orientation in the world, as a
//! unit quaternion `[w, x, y, z]` or as its three axes. Pixel (i, j) (column i, row j from the
//! top-left) looks along `z + x (i + 0.5 - w/2) / f + y (j + 0.5 - h/2) / f`, f the focal length in
//! pixels.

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
    /// Focal length \[px\] (square pixels, principal point at the image centre).
    pub focal: f64,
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
        Ok(Pinhole { origin, right: r, down: d, forward: r.cross(&d), focal, width, height, max_range })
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
        let x = (i as f64 + 0.5 - 0.5 * self.width as f64) / self.focal;
        let y = (j as f64 + 0.5 - 0.5 * self.height as f64) / self.focal;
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
        let u = c.dot(&self.right) / z * self.focal + 0.5 * self.width as f64;
        let v = c.dot(&self.down) / z * self.focal + 0.5 * self.height as f64;
        if !(u >= 0.0 && v >= 0.0 && u < self.width as f64 && v < self.height as f64) {
            return None;
        }
        Some((v as usize * self.width + u as usize, c.norm()))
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

    /// Range up to which pixel `k`'s ray is known free \[m\] (0 for a missing reading).
    #[inline]
    pub fn free_to(&self, k: usize) -> f64 {
        match self.pixels[k] {
            Pixel::Missing => 0.0,
            Pixel::Nothing => self.camera.max_range,
            Pixel::Surface(r) | Pixel::Body(r) => r,
        }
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
