//! Obstacle point clouds with a spatial index built once when the cloud is constructed (once per
//! sensor frame), so that every query per tick (closest point to the backbone, every clearance
//! minimum along it, the nearest samples of the safety rows) visits a few leaves instead of all
//! M points.
//!
//! The index is a k-d tree whose nodes keep the tight bounding box of their points ([`BoxTree`],
//! median split along the longest side of its region, leaves of [`LEAF`] points). Sensor clouds are
//! surfaces, and the backbone is centimetres away from them: a tree that prunes by its splitting
//! planes only (kiddo's `ImmutableKdTree`) visits the empty space around a curved surface and
//! measured about 19 us per backbone query at 10^5 points on spheres, against about 2 us here
//! (criterion bench `cloud`, group "cloud nearest point"; docs/point-clouds.md).
//!
//! The index answers exactly what a linear scan answers: distances are computed as the scan
//! computes them (`(p - x).norm()`), boxes are pruned only when they are farther than the best
//! distance by more than rounding, and ties go to the lower point index, so results are
//! bit-identical to [`brute_nearest`] and [`brute_nearest_k`].
//!
//! Optional voxel down-sampling ([`PointCloud::downsampled`]) replaces the points of each cubic
//! voxel of edge `h` by the voxel's centre; every original point is then within half the voxel
//! diagonal, `sqrt(3) h / 2`, of a kept point and vice versa, so the distance from any point in
//! space to the cloud changes by at most that much ([`PointCloud::distance_error`]), and the
//! safety filter widens its margin by it.

use std::collections::HashSet;
use std::sync::Arc;

use nalgebra::Vector3;

use crate::error::{check_coordinates, invalid, Result};

/// Points per leaf of the tree.
pub const LEAF: usize = 16;

/// A box is skipped only when its squared distance exceeds the best squared distance by this
/// relative amount: covers the rounding of both (a few ulps), so no tie is missed.
const PRUNE_SLACK: f64 = 1e-9;

/// Clouds smaller than this are scanned (a tree of one or two leaves buys nothing); the answers
/// are the same either way.
const SCAN_BELOW: usize = 64;

#[derive(Debug)]
struct Inner {
    points: Vec<Vector3<f64>>,
    tree: Option<BoxTree>,
    distance_error: f64,
    /// Per-point motion (empty: every point static, as sensed clouds without a map are).
    motion: Vec<PointMotion>,
}

/// How one cloud point may move \[m/s\]: a velocity estimate and a speed it may exceed it by
/// (an unknown velocity is velocity 0 with `uncertainty` the stated speed bound). The safety rows
/// take the worst closing speed, `n . velocity - uncertainty`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointMotion {
    pub velocity: Vector3<f64>,
    pub uncertainty: f64,
}

/// Points evenly spread on the unit sphere (Fibonacci lattice).
pub fn fibonacci_sphere(n: usize) -> Vec<Vector3<f64>> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..n)
        .map(|k| {
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            let a = golden * k as f64;
            Vector3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// An immutable obstacle point cloud \[m\] with its index. Cloning is cheap (shared).
#[derive(Debug, Clone)]
pub struct PointCloud(Arc<Inner>);

impl Default for PointCloud {
    fn default() -> Self {
        PointCloud::new(Vec::new())
    }
}

impl PartialEq for PointCloud {
    fn eq(&self, other: &Self) -> bool {
        self.0.points == other.0.points && self.0.distance_error == other.0.distance_error && self.0.motion == other.0.motion
    }
}

impl std::ops::Deref for PointCloud {
    type Target = [Vector3<f64>];
    fn deref(&self) -> &[Vector3<f64>] {
        &self.0.points
    }
}

impl From<Vec<Vector3<f64>>> for PointCloud {
    fn from(points: Vec<Vector3<f64>>) -> Self {
        PointCloud::new(points)
    }
}

impl PointCloud {
    /// Indexes `points` (finite coordinates expected; see [`PointCloud::from_rows`] for checked
    /// input).
    pub fn new(points: Vec<Vector3<f64>>) -> Self {
        Self::with_error(points, 0.0)
    }

    /// The same cloud without an index: every query scans all points. The reference the
    /// indexed path is tested and benchmarked against.
    pub fn unindexed(points: Vec<Vector3<f64>>) -> Self {
        PointCloud(Arc::new(Inner { points, tree: None, distance_error: 0.0, motion: Vec::new() }))
    }

    /// Indexes `points` that stand for a surface known only to within `distance_error` \[m\]
    /// (e.g. the merge of down-sampled clouds).
    pub fn with_error(points: Vec<Vector3<f64>>, distance_error: f64) -> Self {
        let tree = (points.len() >= SCAN_BELOW).then(|| BoxTree::new(&points));
        PointCloud(Arc::new(Inner { points, tree, distance_error: distance_error.max(0.0), motion: Vec::new() }))
    }

    /// [`PointCloud::with_error`] with one [`PointMotion`] per point (a map's cloud of moving
    /// surfaces); `motion` of another length than `points` is an error naming it.
    pub fn with_motion(points: Vec<Vector3<f64>>, distance_error: f64, motion: Vec<PointMotion>) -> Result<Self> {
        if motion.len() != points.len() {
            return Err(invalid("motion", format!("one motion per point ({})", points.len()), motion.len()));
        }
        if motion.iter().any(|m| !(m.velocity.iter().all(|v| v.is_finite()) && m.uncertainty.is_finite() && m.uncertainty >= 0.0)) {
            return Err(invalid("motion", "finite velocities and non-negative finite uncertainties [m/s]", "a non-finite value"));
        }
        let tree = (points.len() >= SCAN_BELOW).then(|| BoxTree::new(&points));
        Ok(PointCloud(Arc::new(Inner { points, tree, distance_error: distance_error.max(0.0), motion })))
    }

    /// Per-point motion (empty when the cloud is static).
    pub fn motion(&self) -> &[PointMotion] {
        &self.0.motion
    }

    /// Largest worst-case speed of any point, `|velocity| + uncertainty` \[m/s\] (0 when static).
    pub fn max_speed(&self) -> f64 {
        self.0.motion.iter().map(|m| m.velocity.norm() + m.uncertainty).fold(0.0, f64::max)
    }

    /// [`PointCloud::nearest_k`] with each point's motion (default, static, when the cloud has none).
    pub fn nearest_k_moving(&self, x: &Vector3<f64>, k: usize) -> Vec<(f64, Vector3<f64>, PointMotion)> {
        let idx: Vec<(f64, usize)> = match &self.0.tree {
            None => brute_nearest_k_index(&self.0.points, x, k),
            Some(tree) => tree.nearest_k(x, k),
        };
        idx.into_iter().map(|(d, i)| (d, self.0.points[i], self.0.motion.get(i).copied().unwrap_or_default())).collect()
    }

    /// From (M, 3) rows `x, y, z` \[m\], row-major; `voxel` \[m\] > 0 down-samples.
    pub fn from_rows(rows: &[f64], voxel: Option<f64>) -> Result<Self> {
        if !rows.len().is_multiple_of(3) {
            return Err(invalid("points", "rows of 3 values (x, y, z)", format!("{} values", rows.len())));
        }
        check_coordinates("points", rows)?;
        let points = rows.chunks_exact(3).map(|c| Vector3::new(c[0], c[1], c[2])).collect();
        match voxel {
            None => Ok(PointCloud::new(points)),
            Some(h) => PointCloud::downsampled(points, h),
        }
    }

    /// One point per occupied voxel of edge `voxel` \[m\] (its centre), in the order the voxels
    /// are first hit; the distance to the cloud then changes by at most `sqrt(3) voxel / 2`.
    pub fn downsampled(points: Vec<Vector3<f64>>, voxel: f64) -> Result<Self> {
        if !(voxel.is_finite() && voxel > 0.0) {
            return Err(invalid("voxel_size", "a positive finite voxel edge [m]", voxel));
        }
        let mut seen: HashSet<[i64; 3]> = HashSet::with_capacity(points.len() / 4 + 1);
        let mut kept = Vec::new();
        for p in &points {
            let key = [(p.x / voxel).floor() as i64, (p.y / voxel).floor() as i64, (p.z / voxel).floor() as i64];
            if seen.insert(key) {
                kept.push(Vector3::new((key[0] as f64 + 0.5) * voxel, (key[1] as f64 + 0.5) * voxel, (key[2] as f64 + 0.5) * voxel));
            }
        }
        Ok(Self::with_error(kept, 0.5 * 3f64.sqrt() * voxel))
    }

    /// The points \[m\].
    pub fn points(&self) -> &[Vector3<f64>] {
        &self.0.points
    }

    /// Bound on how much closer the true surface may be to any point than this cloud says
    /// \[m\] (0 unless down-sampled).
    pub fn distance_error(&self) -> f64 {
        self.0.distance_error
    }

    /// Whether an index (rather than a scan) answers the queries.
    pub fn indexed(&self) -> bool {
        self.0.tree.is_some()
    }

    /// The point nearest to `x` and its distance (`(inf, 0)` for an empty cloud); ties go to the
    /// lower index, as in [`brute_nearest`].
    pub fn nearest(&self, x: &Vector3<f64>) -> (f64, Vector3<f64>) {
        match &self.0.tree {
            None => brute_nearest(&self.0.points, x),
            Some(tree) => match tree.nearest_k(x, 1).first() {
                Some(&(d, i)) => (d, self.0.points[i]),
                None => brute_nearest(&self.0.points, x),
            },
        }
    }

    /// The `k` points nearest to `x` (fewer if the cloud is smaller) with their distances, by
    /// increasing distance, ties by index, as in [`brute_nearest_k`].
    pub fn nearest_k(&self, x: &Vector3<f64>, k: usize) -> Vec<(f64, Vector3<f64>)> {
        match &self.0.tree {
            None => brute_nearest_k(&self.0.points, x, k),
            Some(tree) => tree.nearest_k(x, k).into_iter().map(|(d, i)| (d, self.0.points[i])).collect(),
        }
    }

    /// Typical spacing near `x` \[m\]: the mean nearest-neighbour distance among the 6 points
    /// closest to `x` (0 with fewer than 2 points).
    pub fn spacing(&self, x: &Vector3<f64>) -> f64 {
        if self.0.points.len() < 2 {
            return 0.0;
        }
        let near = self.nearest_k(x, 6);
        let total: f64 = near
            .iter()
            .enumerate()
            .map(|(i, (_, p))| near.iter().enumerate().filter(|(j, _)| *j != i).map(|(_, (_, q))| (p - q).norm()).fold(f64::INFINITY, f64::min))
            .sum();
        total / near.len() as f64
    }

    /// How much closer than the sample nearest to `x` the sampled surface may be \[m\]: between
    /// samples of spacing h the unseen surface can be up to h/sqrt(3) closer (the circumcentre of
    /// a lattice triangle), plus a down-sampled cloud's own bound (half a voxel diagonal). The
    /// barrier rows and the escape planner keep the margin plus this
    /// ([`crate::navigation::safety::hidden_surface`]).
    pub fn unseen_surface(&self, x: &Vector3<f64>) -> f64 {
        self.spacing(x) / 3f64.sqrt() + self.distance_error()
    }
}

/// A k-d tree over points with the tight bounding box of every node.
#[derive(Debug)]
pub struct BoxTree {
    /// The points in tree order (each leaf a contiguous range) and their original indices.
    points: Vec<Vector3<f64>>,
    index: Vec<usize>,
    nodes: Vec<Node>,
}

#[derive(Debug, Clone, Copy)]
struct Node {
    lo: [f64; 3],
    hi: [f64; 3],
    /// Range of `points` below this node.
    start: usize,
    end: usize,
    /// Children (both 0 for a leaf; the root is node 0 and never a child).
    left: usize,
    right: usize,
}

impl Node {
    /// Squared distance from `x` to the box (0 inside).
    fn dist2(&self, x: &Vector3<f64>) -> f64 {
        let mut d2 = 0.0;
        for a in 0..3 {
            let g = (self.lo[a] - x[a]).max(x[a] - self.hi[a]).max(0.0);
            d2 += g * g;
        }
        d2
    }
}

/// The axis-aligned bounds (least and greatest coordinate per axis) of `points`; infinite
/// (inverted) for none.
fn bounds(points: &[Vector3<f64>]) -> ([f64; 3], [f64; 3]) {
    let mut region = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for p in points {
        for a in 0..3 {
            region.0[a] = region.0[a].min(p[a]);
            region.1[a] = region.1[a].max(p[a]);
        }
    }
    region
}

impl BoxTree {
    /// Builds the tree over `points` (finite coordinates): O(M log M).
    pub fn new(points: &[Vector3<f64>]) -> Self {
        // The selections move (coordinate on the node's split axis, original index) pairs, 16
        // bytes, not the points with their indices (32): the camera map rebuilds this tree every
        // frame, and the moves were most of its cost. The keys are the points' coordinates and
        // the selection sees only the outcomes of its comparisons, so it moves the pairs as it
        // moved the points: the same tree (checked against that build in the tests).
        let mut entries: Vec<(f64, usize)> = (0..points.len()).map(|i| (0.0, i)).collect();
        let mut nodes = Vec::with_capacity(2 * points.len() / LEAF + 2);
        if !entries.is_empty() {
            let n = entries.len();
            Self::build(points, &mut entries, 0, n, bounds(points), &mut nodes);
        }
        let index: Vec<usize> = entries.into_iter().map(|(_, i)| i).collect();
        BoxTree { points: index.iter().map(|&i| points[i]).collect(), index, nodes }
    }

    /// Builds the subtree of `entries[start..end]` (indices into `points`) inside the region
    /// `lo..hi` (the box the splits above leave it); returns its node. The split axis is the
    /// region's longest side (no pass over the points per level); every node's tight box is the
    /// union of its children's, the leaves' from their points.
    fn build(points: &[Vector3<f64>], entries: &mut [(f64, usize)], start: usize, end: usize, region: ([f64; 3], [f64; 3]), nodes: &mut Vec<Node>) -> usize {
        let id = nodes.len();
        nodes.push(Node { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], start, end, left: 0, right: 0 });
        if end - start <= LEAF {
            let n = &mut nodes[id];
            for &(_, i) in &entries[start..end] {
                let p = &points[i];
                for a in 0..3 {
                    n.lo[a] = n.lo[a].min(p[a]);
                    n.hi[a] = n.hi[a].max(p[a]);
                }
            }
            return id;
        }
        let (lo, hi) = region;
        let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
        let mid = (end - start) / 2;
        let range = &mut entries[start..end];
        for e in range.iter_mut() {
            e.0 = points[e.1][axis];
        }
        range.select_nth_unstable_by(mid, |p, q| p.0.total_cmp(&q.0));
        let split = range[mid].0;
        let (mut left_hi, mut right_lo) = (hi, lo);
        left_hi[axis] = split;
        right_lo[axis] = split;
        let left = Self::build(points, entries, start, start + mid, (lo, left_hi), nodes);
        let right = Self::build(points, entries, start + mid, end, (right_lo, hi), nodes);
        let (l, r) = (nodes[left], nodes[right]);
        let n = &mut nodes[id];
        for a in 0..3 {
            n.lo[a] = l.lo[a].min(r.lo[a]);
            n.hi[a] = l.hi[a].max(r.hi[a]);
        }
        n.left = left;
        n.right = right;
        id
    }

    /// The `k` nearest points to `x` as (distance, original index), by increasing distance, ties
    /// by index.
    pub fn nearest_k(&self, x: &Vector3<f64>, k: usize) -> Vec<(f64, usize)> {
        let k = k.min(self.points.len());
        let mut best: Vec<(f64, usize)> = Vec::with_capacity(k + 1);
        if k == 0 || self.nodes.is_empty() {
            return best;
        }
        let worse = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
        // Depth first, nearer child first; a box is skipped once k points are certainly closer.
        let mut stack: Vec<(usize, f64)> = Vec::with_capacity(64);
        stack.push((0, self.nodes[0].dist2(x)));
        while let Some((id, d2)) = stack.pop() {
            if best.len() == k {
                let kth = best[k - 1].0;
                if d2 > kth * kth * (1.0 + PRUNE_SLACK) {
                    continue;
                }
            }
            let n = &self.nodes[id];
            if n.left == 0 {
                for j in n.start..n.end {
                    let c = ((self.points[j] - x).norm(), self.index[j]);
                    if best.len() < k || worse(&c, &best[k - 1]).is_lt() {
                        let at = best.partition_point(|b| worse(b, &c).is_lt());
                        best.insert(at, c);
                        best.truncate(k);
                    }
                }
            } else {
                let (a, b) = (n.left, n.right);
                let (da, db) = (self.nodes[a].dist2(x), self.nodes[b].dist2(x));
                // Pushed last, popped first: the nearer child.
                if da <= db {
                    stack.push((b, db));
                    stack.push((a, da));
                } else {
                    stack.push((a, da));
                    stack.push((b, db));
                }
            }
        }
        best
    }
}

/// Linear-scan reference: the point of `points` nearest to `x` (first index among ties).
pub fn brute_nearest(points: &[Vector3<f64>], x: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let mut best = (f64::INFINITY, Vector3::zeros());
    for p in points {
        let n = (x - p).norm();
        if n < best.0 {
            best = (n, *p);
        }
    }
    best
}

/// Linear-scan reference: the `k` points nearest to `x`, by increasing distance, ties by index.
pub fn brute_nearest_k(points: &[Vector3<f64>], x: &Vector3<f64>, k: usize) -> Vec<(f64, Vector3<f64>)> {
    brute_nearest_k_index(points, x, k).into_iter().map(|(d, i)| (d, points[i])).collect()
}

/// [`brute_nearest_k`] as (distance, index).
fn brute_nearest_k_index(points: &[Vector3<f64>], x: &Vector3<f64>, k: usize) -> Vec<(f64, usize)> {
    let mut near: Vec<(f64, usize)> = points.iter().enumerate().map(|(i, p)| ((p - x).norm(), i)).collect();
    let k = near.len().min(k);
    let by = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    if k > 0 && k < near.len() {
        near.select_nth_unstable_by(k - 1, by);
    }
    near.truncate(k);
    near.sort_unstable_by(by);
    near
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_and_tiny_clouds_answer_like_the_scan() {
        let c = PointCloud::default();
        assert_eq!(c.nearest(&Vector3::zeros()).0, f64::INFINITY);
        assert!(c.nearest_k(&Vector3::zeros(), 4).is_empty());
        let c = PointCloud::new(vec![Vector3::x(), Vector3::y()]);
        assert!(!c.indexed());
        assert_eq!(c.nearest(&Vector3::new(0.9, 0.0, 0.0)).1, Vector3::x());
    }

    #[test]
    fn ties_go_to_the_lower_index() {
        // A lattice queried at cell centres: many exactly equidistant points.
        let pts: Vec<Vector3<f64>> = (0..1000).map(|i| Vector3::new((i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64)).collect();
        let c = PointCloud::new(pts.clone());
        assert!(c.indexed());
        for q in [Vector3::new(4.5, 4.5, 4.5), Vector3::new(0.5, 0.0, 0.0), Vector3::new(2.0, 3.5, 9.5)] {
            assert_eq!(c.nearest(&q), brute_nearest(&pts, &q));
            assert_eq!(c.nearest_k(&q, 6), brute_nearest_k(&pts, &q, 6));
        }
    }

    /// The build as it was, moving the points with their indices: the reference of the layout.
    fn reference_build(entries: &mut [(Vector3<f64>, usize)], start: usize, end: usize, region: ([f64; 3], [f64; 3]), nodes: &mut Vec<Node>) -> usize {
        let id = nodes.len();
        nodes.push(Node { lo: [f64::INFINITY; 3], hi: [f64::NEG_INFINITY; 3], start, end, left: 0, right: 0 });
        if end - start <= LEAF {
            for (p, _) in &entries[start..end] {
                for a in 0..3 {
                    nodes[id].lo[a] = nodes[id].lo[a].min(p[a]);
                    nodes[id].hi[a] = nodes[id].hi[a].max(p[a]);
                }
            }
            return id;
        }
        let (lo, hi) = region;
        let axis = (0..3).max_by(|&a, &b| (hi[a] - lo[a]).total_cmp(&(hi[b] - lo[b]))).unwrap_or(0);
        let mid = (end - start) / 2;
        entries[start..end].select_nth_unstable_by(mid, |p, q| p.0[axis].total_cmp(&q.0[axis]));
        let split = entries[start + mid].0[axis];
        let (mut left_hi, mut right_lo) = (hi, lo);
        left_hi[axis] = split;
        right_lo[axis] = split;
        let left = reference_build(entries, start, start + mid, (lo, left_hi), nodes);
        let right = reference_build(entries, start + mid, end, (right_lo, hi), nodes);
        let (l, r) = (nodes[left], nodes[right]);
        for a in 0..3 {
            nodes[id].lo[a] = l.lo[a].min(r.lo[a]);
            nodes[id].hi[a] = l.hi[a].max(r.hi[a]);
        }
        (nodes[id].left, nodes[id].right) = (left, right);
        id
    }

    #[test]
    fn the_tree_is_laid_out_as_the_build_moving_points_laid_it_out() {
        // Voxel centres in a shuffled order (many equal coordinates, as a map's cloud has), a
        // plain lattice, random points, and sizes around the leaf and the scan threshold.
        let mut rng = 0x2545_f491_4f6c_dd1du64;
        let mut next = move || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        let mut clouds: Vec<Vec<Vector3<f64>>> = Vec::new();
        let mut voxels: Vec<Vector3<f64>> =
            (0..6000).map(|i| Vector3::new((i % 23) as f64 * 1e-3, ((i / 23) % 17) as f64 * 1e-3, (i / 391) as f64 * 1e-3 + 5e-4)).collect();
        for i in (1..voxels.len()).rev() {
            voxels.swap(i, (next() % (i as u64 + 1)) as usize);
        }
        clouds.push(voxels);
        clouds.push((0..1000).map(|i| Vector3::new((i % 10) as f64, ((i / 10) % 10) as f64, (i / 100) as f64)).collect());
        for n in [17, 33, 64, 65, 257, 3001] {
            clouds.push((0..n).map(|_| Vector3::new((next() % 1000) as f64 * 1e-3, (next() % 7) as f64, -((next() % 100) as f64))).collect());
        }
        for pts in &clouds {
            let tree = BoxTree::new(pts);
            let mut entries: Vec<(Vector3<f64>, usize)> = pts.iter().copied().zip(0..).collect();
            let mut nodes = Vec::new();
            let n = entries.len();
            reference_build(&mut entries, 0, n, bounds(pts), &mut nodes);
            assert_eq!(tree.index, entries.iter().map(|e| e.1).collect::<Vec<_>>(), "{} points", pts.len());
            assert_eq!(tree.points, entries.iter().map(|e| e.0).collect::<Vec<_>>());
            assert_eq!(format!("{:?}", tree.nodes), format!("{nodes:?}"));
        }
    }

    #[test]
    fn bad_voxel_size_names_the_argument() {
        let e = PointCloud::from_rows(&[0.0; 3], Some(0.0)).unwrap_err();
        assert!(e.to_string().starts_with("voxel_size: expected"), "{e}");
        let e = PointCloud::from_rows(&[0.0; 4], None).unwrap_err();
        assert!(e.to_string().starts_with("points: expected"), "{e}");
    }
}
