//! Surfaces of one depth frame grouped into clusters (4-connected surface pixels whose ranges
//! differ by less than a jump), and clusters followed from frame to frame so that each gets a
//! velocity: the velocity of its visible centroid, low-pass filtered. A cluster seen for fewer
//! than `settle` frames has an unknown velocity (the map's speed bound).

use nalgebra::Vector3;

use super::frame::{DepthFrame, Pixel};

/// One cluster of surface pixels.
#[derive(Debug, Clone)]
pub struct Cluster {
    /// Mean of its surface points \[m\].
    pub centroid: Vector3<f64>,
    /// Diagonal of its points' bounding box \[m\].
    pub extent: f64,
    /// Least range of its pixels \[m\].
    pub near: f64,
    /// Its width across the view: the larger side of its points' bounding box in the image
    /// plane's two directions (camera right and down) \[m\].
    pub width: f64,
    pub pixels: usize,
    /// Velocity estimate \[m/s\] and the speed it may be off by \[m/s\].
    pub velocity: Vector3<f64>,
    pub uncertainty: f64,
    /// Frames it has been followed for.
    pub age: usize,
}

/// Labels the surface pixels of `frame` (`usize::MAX` for the others) and returns the clusters;
/// `rays`: every pixel's unit ray ([`super::Pinhole::rays`]).
pub fn label(frame: &DepthFrame, rays: &[Vector3<f64>], jump: f64, labels: &mut Vec<usize>) -> Vec<Cluster> {
    let (w, h) = (frame.camera.width, frame.camera.height);
    let n = w * h;
    labels.clear();
    labels.resize(n, usize::MAX);
    let range = |k: usize| match frame.pixels[k] {
        Pixel::Surface(r) => Some(r),
        _ => None,
    };
    let mut clusters = Vec::new();
    let mut stack = Vec::new();
    let mut lo = [0.0; 3];
    let mut hi = [0.0; 3];
    let cam = &frame.camera;
    for seed in 0..n {
        if labels[seed] != usize::MAX || range(seed).is_none() {
            continue;
        }
        let id = clusters.len();
        labels[seed] = id;
        stack.push(seed);
        let (mut sum, mut count) = (Vector3::zeros(), 0usize);
        lo.fill(f64::INFINITY);
        hi.fill(f64::NEG_INFINITY);
        let (mut near, mut xlo, mut xhi, mut ylo, mut yhi) = (f64::INFINITY, f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
        // Flood fill: a neighbour joins when its range is within `jump` of this pixel's.
        while let Some(k) = stack.pop() {
            let r = range(k).unwrap_or(0.0);
            let p = cam.origin + rays[k] * r;
            sum += p;
            count += 1;
            near = near.min(r);
            let (x, y) = ((p - cam.origin).dot(&cam.right), (p - cam.origin).dot(&cam.down));
            (xlo, xhi, ylo, yhi) = (xlo.min(x), xhi.max(x), ylo.min(y), yhi.max(y));
            for a in 0..3 {
                lo[a] = lo[a].min(p[a]);
                hi[a] = hi[a].max(p[a]);
            }
            let (i, j) = (k % w, k / w);
            let mut visit = |m: usize| {
                if labels[m] == usize::MAX {
                    if let Some(rm) = range(m) {
                        if (rm - r).abs() < jump {
                            labels[m] = id;
                            stack.push(m);
                        }
                    }
                }
            };
            if i > 0 {
                visit(k - 1);
            }
            if i + 1 < w {
                visit(k + 1);
            }
            if j > 0 {
                visit(k - w);
            }
            if j + 1 < h {
                visit(k + w);
            }
        }
        let extent = (0..3).map(|a| (hi[a] - lo[a]).powi(2)).sum::<f64>().sqrt();
        let width = (xhi - xlo).max(yhi - ylo);
        clusters.push(Cluster { centroid: sum / count as f64, extent, near, width, pixels: count, velocity: Vector3::zeros(), uncertainty: 0.0, age: 0 });
    }
    clusters
}

/// Gives each of `now`'s clusters a velocity from the nearest cluster of `before` (`dt` \[s\]
/// earlier) whose centroid lies within `gate` plus half its extent (a visible part that the body
/// hides or uncovers moves the centroid by up to that); unmatched ones
/// (new, or split off) get `speed_bound` as their uncertainty.
#[allow(clippy::too_many_arguments)]
pub fn follow(before: &[Cluster], now: &mut [Cluster], dt: f64, gate: f64, jitter: f64, speed_bound: f64, settle: usize, gain: f64) {
    for c in now.iter_mut() {
        let best = before
            .iter()
            .map(|b| ((b.centroid - c.centroid).norm(), b))
            .filter(|(d, b)| *d <= gate + 0.5 * b.extent.max(c.extent))
            .min_by(|a, b| a.0.total_cmp(&b.0));
        match best {
            Some((_, b)) => {
                let raw = (c.centroid - b.centroid) / dt;
                // A step beyond the bound's plus `jitter` (the centroid's pixel quantisation):
                // the visible centroid jumped (the body hid or uncovered a part, the cluster
                // split), not the surface; the estimate is kept as it was.
                c.velocity = if (c.centroid - b.centroid).norm() > speed_bound * dt + jitter {
                    b.velocity
                } else if b.age == 0 {
                    raw
                } else {
                    b.velocity + (raw - b.velocity) * gain
                };
                c.age = b.age + 1;
                c.uncertainty = if c.age < settle { speed_bound } else { (0.5 * c.velocity.norm() + 0.1 * speed_bound).min(speed_bound) };
            }
            None => {
                c.velocity = Vector3::zeros();
                c.uncertainty = speed_bound;
                c.age = 0;
            }
        }
    }
}
