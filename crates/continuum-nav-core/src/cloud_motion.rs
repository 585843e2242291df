//! Motion of a point cloud from successive frames, so that a sensed cloud is not taken as static.
//!
//! Each frame's points are grouped into clusters (points within `link` of each other through a
//! chain of neighbours, on a voxel grid of edge `link`: occupied voxels that touch, faces, edges or
//! corners, are one cluster). Every point is matched to its nearest point of the previous frame;
//! a match is accepted when it is at most `speed_bound * dt` plus twice the two frames' distance
//! error away (a surface moving within the bound; a down-sampled cloud's voxel centres jump by up
//! to a voxel; a point that just came into view matches a neighbour further away and is not
//! counted). A cluster's velocity is the mean step of its accepted matches over `dt`; its
//! uncertainty, [`SIGMAS`] standard errors of that mean (the steps' scatter over the cluster: a
//! rigid translation of fixed samples gives 0; noise, samples sliding over a moving surface and
//! voxel jumps widen it), at most `speed_bound`. A cluster with fewer than [`MIN_MATCHES`]
//! accepted matches (the first frame, a new object, one faster than the bound) gets velocity 0
//! and uncertainty `speed_bound`: an unknown velocity is the stated speed bound, not zero.

use std::collections::HashMap;

use nalgebra::Vector3;

use crate::cloud::{PointCloud, PointMotion};
use crate::error::Result;

/// Fewest accepted matches that give a cluster a velocity (fewer: unknown, the speed bound).
pub const MIN_MATCHES: usize = 3;
/// Standard errors of a cluster's mean step in its velocity's uncertainty.
pub const SIGMAS: f64 = 3.0;

/// Follows a point cloud from frame to frame (see the module documentation).
#[derive(Debug, Clone, Default)]
pub struct CloudMotion {
    previous: Option<PointCloud>,
}

/// Clusters of `points`: the cluster index of each point and the number of clusters.
pub fn clusters(points: &[Vector3<f64>], link: f64) -> (Vec<usize>, usize) {
    let cell = |p: &Vector3<f64>| ((p.x / link).floor() as i64, (p.y / link).floor() as i64, (p.z / link).floor() as i64);
    let mut voxels: HashMap<(i64, i64, i64), usize> = HashMap::with_capacity(points.len());
    let keys: Vec<(i64, i64, i64)> = points.iter().map(cell).collect();
    for k in &keys {
        let n = voxels.len();
        voxels.entry(*k).or_insert(n);
    }
    let mut parent: Vec<usize> = (0..voxels.len()).collect();
    fn root(parent: &mut [usize], mut i: usize) -> usize {
        while parent[i] != i {
            parent[i] = parent[parent[i]];
            i = parent[i];
        }
        i
    }
    for (&(x, y, z), &i) in &voxels {
        for dx in -1..=1 {
            for dy in -1..=1 {
                for dz in -1..=1 {
                    if let Some(&j) = voxels.get(&(x + dx, y + dy, z + dz)) {
                        let (a, b) = (root(&mut parent, i), root(&mut parent, j));
                        if a != b {
                            parent[a.max(b)] = a.min(b);
                        }
                    }
                }
            }
        }
    }
    let mut label = vec![usize::MAX; voxels.len()];
    let mut count = 0;
    let mut of_point = Vec::with_capacity(points.len());
    for k in &keys {
        let r = root(&mut parent, voxels[k]);
        if label[r] == usize::MAX {
            label[r] = count;
            count += 1;
        }
        of_point.push(label[r]);
    }
    (of_point, count)
}

impl CloudMotion {
    /// Forgets the previous frame.
    pub fn clear(&mut self) {
        self.previous = None;
    }

    /// The frame `cloud`, `dt` \[s\] after the previous one, with one [`PointMotion`] per point;
    /// `speed_bound` \[m/s\] and `link` \[m\] as in the module documentation. An empty cloud, or
    /// one that already carries motion (a map's), passes unchanged.
    pub fn update(&mut self, cloud: &PointCloud, dt: f64, speed_bound: f64, link: f64) -> Result<PointCloud> {
        if cloud.is_empty() || !cloud.motion().is_empty() {
            self.previous = None;
            return Ok(cloud.clone());
        }
        let (label, n) = clusters(cloud, link.max(1e-9));
        let unknown = PointMotion { velocity: Vector3::zeros(), uncertainty: speed_bound };
        let mut motion = vec![unknown; cloud.len()];
        if let Some(prev) = self.previous.as_ref().filter(|_| dt > 0.0) {
            // A down-sampled cloud's voxel centres jump by up to a voxel (twice the distance error)
            // at once: such a step is motion, averaged over the cluster.
            let gate = speed_bound * dt + 2.0 * (cloud.distance_error() + prev.distance_error()) + 1e-9;
            let steps: Vec<Vector3<f64>> = cloud.iter().map(|p| p - prev.nearest(p).1).collect();
            let mut sum = vec![Vector3::zeros(); n];
            let mut accepted = vec![0usize; n];
            for (d, &c) in steps.iter().zip(&label) {
                if d.norm() <= gate {
                    sum[c] += d;
                    accepted[c] += 1;
                }
            }
            let velocity: Vec<Vector3<f64>> = sum.iter().zip(&accepted).map(|(s, &k)| if k > 0 { s / (k as f64 * dt) } else { Vector3::zeros() }).collect();
            let mut square = vec![0.0f64; n];
            for (d, &c) in steps.iter().zip(&label) {
                if d.norm() <= gate {
                    square[c] += (d / dt - velocity[c]).norm_squared();
                }
            }
            for (m, &c) in motion.iter_mut().zip(&label) {
                let k = accepted[c];
                if k >= MIN_MATCHES {
                    // SIGMAS standard errors of the mean step (its scatter over the cluster: noise,
                    // samples sliding over a moving surface, voxel jumps).
                    let se = (square[c] / (k * (k - 1)) as f64).sqrt();
                    *m = PointMotion { velocity: velocity[c], uncertainty: (SIGMAS * se).min(speed_bound) };
                }
            }
        }
        let out = PointCloud::with_motion(cloud.to_vec(), cloud.distance_error(), motion)?;
        self.previous = Some(cloud.clone());
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball(center: Vector3<f64>, r: f64, n: usize) -> Vec<Vector3<f64>> {
        crate::cloud::fibonacci_sphere(n).into_iter().map(|u| center + u * r).collect()
    }

    #[test]
    fn two_separate_balls_are_two_clusters_and_one_ball_one() {
        let mut pts = ball(Vector3::zeros(), 0.02, 64);
        let (_, n) = clusters(&pts, 0.02);
        assert_eq!(n, 1);
        pts.extend(ball(Vector3::new(0.2, 0.0, 0.0), 0.02, 64));
        let (label, n) = clusters(&pts, 0.02);
        assert_eq!(n, 2);
        assert!(label[..64].iter().all(|&l| l == label[0]) && label[64..].iter().all(|&l| l != label[0]));
    }

    #[test]
    fn a_translating_ball_gets_its_velocity_a_static_one_zero_and_a_new_one_the_bound() {
        let v = Vector3::new(0.03, -0.02, 0.0);
        let dt = 0.01;
        let mut cm = CloudMotion::default();
        let frame = |k: usize| {
            let mut p = ball(v * (k as f64 * dt), 0.02, 64);
            p.extend(ball(Vector3::new(0.3, 0.0, 0.0), 0.02, 64));
            PointCloud::new(p)
        };
        let first = cm.update(&frame(0), dt, 0.05, 0.02).unwrap();
        assert!(first.motion().iter().all(|m| m.uncertainty == 0.05 && m.velocity == Vector3::zeros()));
        for k in 1..5 {
            let out = cm.update(&frame(k), dt, 0.05, 0.02).unwrap();
            for m in &out.motion()[..64] {
                assert!((m.velocity - v).norm() < 1e-9 && m.uncertainty < 1e-9, "{m:?}");
            }
            assert!(out.motion()[64..].iter().all(|m| m.velocity.norm() < 1e-12 && m.uncertainty < 1e-12));
        }
        // Faster than the bound: unknown, the bound.
        let mut fast = CloudMotion::default();
        fast.update(&PointCloud::new(ball(Vector3::zeros(), 0.02, 64)), dt, 0.05, 0.02).unwrap();
        let out = fast.update(&PointCloud::new(ball(Vector3::new(0.0012, 0.0, 0.0), 0.02, 64)), dt, 0.05, 0.02).unwrap();
        assert!(out.motion().iter().all(|m| m.uncertainty == 0.05));
    }
}
