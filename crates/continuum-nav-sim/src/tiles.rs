//! Culling for the simulated depth camera: the image is cut into square tiles of pixels, the rays
//! of each tile are bounded by one cone from the optical centre (fixed with the camera), and each
//! tick a ball (an obstacle sphere, the bounding ball of a body capsule) is listed only for the
//! tiles whose cone it meets. A ray is then intersected only with its tile's balls: every ball
//! left out misses every ray of the tile, so each pixel reads exactly what the test against every
//! ball gives, at a fraction of the intersections (most of the body's capsules project far from
//! most pixels).

use nalgebra::Vector3;

/// Pixels per tile side.
pub const TILE: usize = 8;

/// Slack on the cone's aperture (its cosine) and on the ball test's distances \[m\]: covers the
/// rounding of the ray directions and of the ray-sphere tests (a few ulps), so no ball that a
/// ray's own test would report met is left out.
const SLACK: f64 = 1e-9;

/// A tile's cone wider than this cosine is not culled (a lens this wide has few pixels per tile
/// anyway): its apertures near 90 degrees would make the corner bound below unsafe.
const WIDEST_COS: f64 = 0.1;

#[derive(Debug, Clone, Copy)]
struct Cone {
    axis: Vector3<f64>,
    cos: f64,
    sin: f64,
}

/// The cones of a camera's tiles.
#[derive(Debug, Clone)]
pub struct Tiles {
    width: usize,
    across: usize,
    cones: Vec<Option<Cone>>,
}

impl Tiles {
    /// The tiles of a `width x height` image whose unit pixel rays are `dirs` (row-major), all on
    /// one image plane (a pinhole's rays).
    pub fn new(dirs: &[Vector3<f64>], width: usize, height: usize) -> Self {
        let (across, down) = (width.div_ceil(TILE), height.div_ceil(TILE));
        let mut cones = Vec::with_capacity(across * down);
        for tj in 0..down {
            for ti in 0..across {
                let (i0, j0) = (ti * TILE, tj * TILE);
                let (i1, j1) = ((i0 + TILE).min(width) - 1, (j0 + TILE).min(height) - 1);
                let corners = [dirs[j0 * width + i0], dirs[j0 * width + i1], dirs[j1 * width + i0], dirs[j1 * width + i1]];
                let axis = corners.iter().sum::<Vector3<f64>>().normalize();
                // The pixel-centre rays of the tile meet the image plane in a rectangle; the set
                // of plane points within an angle below 90 degrees of the axis is a cone cut by a
                // plane, convex, so the largest angle to the axis is at a corner.
                let cos = corners.iter().map(|d| axis.dot(d)).fold(f64::INFINITY, f64::min) - SLACK;
                let cone = (cos.is_finite() && cos > WIDEST_COS).then(|| Cone { axis, cos, sin: (1.0 - cos * cos).sqrt() });
                cones.push(cone);
            }
        }
        Tiles { width, across, cones }
    }

    /// Tiles in the image.
    pub fn len(&self) -> usize {
        self.cones.len()
    }

    /// Whether the image has no tile (never, for a camera with pixels).
    pub fn is_empty(&self) -> bool {
        self.cones.is_empty()
    }

    /// The tile of pixel `k` (row-major).
    #[inline]
    pub fn of(&self, k: usize) -> usize {
        self.at(k % self.width, k / self.width)
    }

    /// The tile of pixel (column `i`, row `j`).
    #[inline]
    pub fn at(&self, i: usize, j: usize) -> usize {
        (j / TILE) * self.across + i / TILE
    }

    /// Whether a ray of tile `t` may meet the ball of centre `v` (relative to the optical centre)
    /// and radius `r` \[m\]: false only when the ball misses the tile's whole cone.
    pub fn may_meet(&self, t: usize, v: &Vector3<f64>, r: f64) -> bool {
        let Some(c) = self.cones[t] else { return true };
        let r = r.abs() + SLACK;
        let n2 = v.norm_squared();
        if !(n2 > r * r) {
            return true;
        }
        // Distance from v to the solid cone, in the half-plane of the axis and v: along the axis
        // d, off it e; the cone's edge there is the unit ray (cos, sin).
        let d = v.dot(&c.axis);
        let e = (n2 - d * d).max(0.0).sqrt();
        let lateral = e * c.cos - d * c.sin;
        if lateral <= 0.0 {
            return true;
        }
        let dist = if d * c.cos + e * c.sin < 0.0 { n2.sqrt() } else { lateral };
        dist <= r
    }
}

/// Per tile, the indices of the balls that may meet its rays (one flat list, rebuilt per tick).
#[derive(Debug, Default)]
pub struct TileLists {
    starts: Vec<u32>,
    items: Vec<u32>,
}

impl TileLists {
    /// For every tile, the balls `i` of `balls` (centre relative to the optical centre, radius)
    /// for which `keep(tile)` holds and [`Tiles::may_meet`].
    pub fn build(tiles: &Tiles, balls: &[(Vector3<f64>, f64)], keep: impl Fn(usize) -> bool) -> Self {
        let mut starts = Vec::with_capacity(tiles.len() + 1);
        let mut items = Vec::new();
        for t in 0..tiles.len() {
            starts.push(items.len() as u32);
            if keep(t) {
                items.extend(balls.iter().enumerate().filter(|(_, (v, r))| tiles.may_meet(t, v, *r)).map(|(i, _)| i as u32));
            }
        }
        starts.push(items.len() as u32);
        TileLists { starts, items }
    }

    /// The balls of tile `t`, in increasing order.
    #[inline]
    pub fn get(&self, t: usize) -> &[u32] {
        &self.items[self.starts[t] as usize..self.starts[t + 1] as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Nearest t >= 0 of the unit ray d from the origin into the ball (v, r), as the camera does.
    fn meets(d: &Vector3<f64>, v: &Vector3<f64>, r: f64) -> bool {
        let oc = -v;
        let (b, c) = (d.dot(&oc), oc.norm_squared() - r * r);
        let disc = b * b - c;
        disc >= 0.0 && (c <= 0.0 || -b + disc.sqrt() >= 0.0)
    }

    #[test]
    fn no_ball_a_ray_meets_is_left_out_and_far_ones_are() {
        let (w, h, f) = (37, 23, 30.0);
        let fw = Vector3::new(0.2, 0.1, 1.0).normalize();
        let right = (Vector3::x() - fw * fw.x).normalize();
        let down = fw.cross(&right);
        let dirs: Vec<Vector3<f64>> = (0..w * h)
            .map(|k| (fw + right * ((k % w) as f64 + 0.5 - 0.5 * w as f64) / f + down * ((k / w) as f64 + 0.5 - 0.5 * h as f64) / f).normalize())
            .collect();
        let tiles = Tiles::new(&dirs, w, h);
        assert_eq!(tiles.len(), 5 * 3);
        let mut balls = Vec::new();
        for a in 0..30 {
            for b in 0..30 {
                // Balls in front, to the sides, behind and around the optical centre.
                let v = Vector3::new(-0.6 + 0.04 * a as f64, -0.5 + 0.035 * b as f64, 0.3 * ((a * 7 + b * 3) % 11) as f64 - 1.2);
                balls.push((v, 0.005 + 0.01 * ((a + b) % 5) as f64));
            }
        }
        balls.push((Vector3::zeros(), 0.01));
        let lists = TileLists::build(&tiles, &balls, |_| true);
        let (mut met, mut culled) = (0, 0);
        for (k, d) in dirs.iter().enumerate() {
            let list = lists.get(tiles.of(k));
            for (i, (v, r)) in balls.iter().enumerate() {
                let listed = list.binary_search(&(i as u32)).is_ok();
                if meets(d, v, *r) {
                    assert!(listed, "pixel {k} meets ball {i} ({v:?}, {r}) that its tile left out");
                    met += 1;
                } else if !listed {
                    culled += 1;
                }
            }
        }
        assert!(met > 1000, "{met}");
        // Most pairs that miss are culled (the test is worth its cost).
        assert!(culled > 8 * (dirs.len() * balls.len() - met) / 10, "{culled}");
        assert!(TileLists::build(&tiles, &balls, |t| t != 3).get(3).is_empty());
    }
}
