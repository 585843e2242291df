//! A sparse probabilistic voxel map fused from depth frames (after OctoMap's log-odds occupancy;
//! free space carved projectively, as nvblox integrates depth), for the navigator and the safety
//! filter: each tick it hands them a [`PointCloud`] of the occupied and the unknown-near-surface
//! voxel centres within [`MapConfig::range`] of the body, each with its motion.
//!
//! What a cell is:
//! - **occupied**: a surface was measured in it (log-odds `+hit` per frame that sees it, `-miss`
//!   per frame whose ray passes through it to a farther surface; removed below 0);
//! - **unknown**: it lies in the shadow of a seen surface (behind it along the camera's ray),
//!   no deeper than the stated bound on how thick an obstacle is behind its visible surface: the
//!   visible front of its cluster mirrored about the cluster's middle plane (nearest range plus
//!   half the cluster's width across the view, plus a pixel's footprint and three range-noise
//!   deviations), and never
//!   deeper than `unknown_depth`. That is "an object is no deeper than it is wide": exact for
//!   spheres, true for boxes and capsules seen across; a rod seen end-on breaks it. Unknown space within that bound is treated as
//!   occupied; the map stores only the boundary of that shadow (the cap at the bound and the side
//!   walls along the silhouette's rays), which is exactly where the closest point of the region to
//!   anything outside it lies. A ray of any camera that passes through an unknown cell makes it free;
//! - **free** (not stored): seen free, or unknown farther than the bound from every seen surface.
//!
//! Carving is projective: every stored cell is projected into every frame, and is passed
//! through when its distance from the camera is less than the smallest range of the 3x3 pixels
//! around its pixel by more than `tau = sqrt(3) voxel + 3 range_noise` (the 3x3 minimum keeps the
//! silhouette cells from being carved by the background next to them). Cells that no frame sees
//! (hidden behind another surface or the robot's body, or out of view) keep their state:
//! **persistence**; an unknown cell that a frame's surface shadows but that frame's shadow did
//! not write is dropped (the shadow moved with the range noise, it is superseded), one hidden by
//! the body or a missing reading is kept; a cell not confirmed (hit, or regenerated as shadow) for `persistence` s is
//! dropped: **decay**. Cells the robot's body passes through are free (the robot is there).
//!
//! Motion: surfaces are clustered in each frame and followed from frame to frame
//! ([`clusters`]); each cell takes its cluster's velocity and the speed that velocity may be off
//! by (the stated `speed_bound` while the cluster is new), which the safety rows take as the
//! point's worst closing speed ([`crate::cloud::PointMotion`]).

mod body;
pub mod clusters;
pub mod frame;

use std::collections::HashMap;
use std::hash::{BuildHasher, Hasher};

use nalgebra::Vector3;

use crate::cloud::{PointCloud, PointMotion};
use crate::error::{invalid, num, Result};
pub use body::BodyBall;
use body::{bounding_ball, BodyRuns, BodyTrack, Reach};
pub use clusters::Cluster;
use frame::RayCache;
pub use frame::{DepthFrame, Pinhole, Pixel};

/// `[sensor.map]`: the camera map's settings.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(deny_unknown_fields, default))]
pub struct MapConfig {
    /// Fuse the camera frames into this map (else the navigator gets each frame's points; with
    /// several cameras the map is required). Off by default: see docs/point-clouds.md for where
    /// it stands against the raw frames.
    pub enabled: bool,
    /// Voxel edge \[m\].
    pub voxel: f64,
    /// Cells within this distance of the body surface go to the navigator \[m\].
    pub range: f64,
    /// Bound on an obstacle's thickness behind its seen surface \[m\] (also at most its
    /// cluster's extent): unknown space that deep behind a seen surface counts as occupied.
    pub unknown_depth: f64,
    /// A cell not confirmed for this long is dropped \[s\].
    pub persistence: f64,
    /// Speed bound of any surface \[m/s\]: the uncertainty of a velocity not yet estimated.
    pub speed_bound: f64,
    /// Standard deviation of the camera's range noise \[m\] (widens the carving tolerance).
    pub range_noise: f64,
    /// Range jump between neighbouring pixels that separates two clusters \[m\].
    pub cluster_jump: f64,
    /// Frames a cluster is followed before its velocity counts as known.
    pub settle: usize,
}

impl Default for MapConfig {
    fn default() -> Self {
        MapConfig {
            enabled: false,
            voxel: 0.001,
            range: 0.04,
            unknown_depth: 0.08,
            persistence: 10.0,
            speed_bound: 0.05,
            range_noise: 5e-4,
            cluster_jump: 0.01,
            settle: 3,
        }
    }
}

/// Log-odds added per hit and taken per miss, and the cap (OctoMap's defaults: p = 0.7 / 0.4,
/// clamped at p = 0.97).
const HIT: f32 = 0.85;
const MISS: f32 = 0.4;
const OCC_MAX: f32 = 3.5;
/// Low-pass gain of the cluster velocities (per frame).
const VELOCITY_GAIN: f64 = 0.2;
/// Static test: a cluster whose hits land, for at least [`STATIC_FRACTION`] of them, in cells
/// occupied since [`STATIC_WINDOW`] s or longer has not moved by a voxel in that window: its
/// velocity is zero, and the speed it may be off by is half a voxel over the window. (Its visible
/// centroid is no estimate: the body passing in front of a static sphere moves it by centimetres
/// per second.) A surface slower than that is followed by the map itself, a voxel at a time.
const STATIC_WINDOW: f64 = 0.25;
const STATIC_FRACTION: f64 = 0.75;
/// Voxel keys are 21 bits per axis around the origin: +-2^20 voxels (+-1 km at 1 mm).
const KEY_BITS: u32 = 21;

impl MapConfig {
    /// Checks every value; the error names the key.
    pub fn validate(&self) -> Result<()> {
        let pos = |k: &str, v: f64, hi: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 && v <= hi {
                Ok(())
            } else {
                Err(invalid(k, format!("a positive value at most {hi}"), num(v)))
            }
        };
        pos("voxel", self.voxel, 0.1)?;
        pos("range", self.range, 1.0)?;
        pos("unknown_depth", self.unknown_depth, 1.0)?;
        pos("persistence", self.persistence, 3600.0)?;
        pos("speed_bound", self.speed_bound, 10.0)?;
        pos("cluster_jump", self.cluster_jump, 1.0)?;
        if !(self.range_noise.is_finite() && (0.0..=0.1).contains(&self.range_noise)) {
            return Err(invalid("range_noise", "a value in [0, 0.1] m", num(self.range_noise)));
        }
        if !(1..=1000).contains(&self.settle) {
            return Err(invalid("settle", "a frame count in [1, 1000]", self.settle));
        }
        Ok(())
    }
}

/// The hand-written hasher of packed voxel keys: one multiply by a 64-bit odd constant and a fold
/// of the high half (keys are already well spread over their 63 bits). Measured against
/// rustc-hash's Fx and std's SipHash in the `map` criterion bench.
#[derive(Debug, Clone, Copy, Default)]
pub struct KeyHasher(u64);

impl Hasher for KeyHasher {
    fn finish(&self) -> u64 {
        let h = self.0.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        h ^ (h >> 29)
    }
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.0 = (self.0 << 8) | u64::from(b);
        }
    }
    fn write_u64(&mut self, v: u64) {
        self.0 = v;
    }
}

/// [`BuildHasher`] of [`KeyHasher`].
#[derive(Debug, Clone, Copy, Default)]
pub struct KeyHash;

impl BuildHasher for KeyHash {
    type Hasher = KeyHasher;
    fn build_hasher(&self) -> KeyHasher {
        KeyHasher(0)
    }
}

/// What a stored cell is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    Occupied,
    Unknown,
}

/// One stored cell (32 bytes).
#[derive(Debug, Clone, Copy)]
pub struct Cell {
    /// Log-odds of occupancy (occupied cells).
    occ: f32,
    /// Time it was last confirmed \[s\].
    stamp: f32,
    /// Time it became occupied \[s\] (the static test; unknown cells: when written).
    born: f32,
    velocity: [f32; 3],
    uncertainty: f32,
    kind: CellKind,
    /// Lower bound of its distance to the body, quantised, and the epoch it was computed at (0:
    /// none): see [`body::BodyTrack`]. In what was padding: the cell stays 32 bytes.
    gap: u16,
    gap_at: u8,
}

/// The voxel map, generic over the hasher of its table (rustc-hash's Fx by default).
#[derive(Clone)]
pub struct VoxelMap<S = rustc_hash::FxBuildHasher> {
    pub config: MapConfig,
    cells: HashMap<u64, Cell, S>,
    /// Last frame's clusters, per camera.
    tracks: Vec<Vec<Cluster>>,
    labels: Vec<usize>,
    /// Per camera, its pixels' rays.
    rays: Vec<RayCache>,
    /// Scratch: the frame's surface pixels within reach of the body.
    surfaces: Vec<Surface>,
    min_free: Vec<Vec<f64>>,
    /// Scratch of the 3x3 minimum (its row pass).
    rows: Vec<f64>,
    /// The body's motion since each cell's distance bound was stored.
    track: BodyTrack,
    last_t: Option<f64>,
    /// Time of the first frame \[s\].
    first_t: Option<f64>,
    cloud: PointCloud,
}

impl<S> std::fmt::Debug for VoxelMap<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("VoxelMap").field("config", &self.config).field("cells", &self.cells.len()).finish()
    }
}

/// What one integration did (for tests and benches).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct IntegrateStats {
    pub hits: usize,
    pub unknown_written: usize,
    pub carved: usize,
    pub superseded: usize,
    pub decayed: usize,
    pub body_freed: usize,
    pub exported: usize,
    pub clusters: usize,
}

impl VoxelMap<rustc_hash::FxBuildHasher> {
    /// An empty map of validated `config`.
    pub fn new(config: MapConfig) -> Result<Self> {
        Self::with_hasher(config)
    }
}

impl<S: BuildHasher + Default> VoxelMap<S> {
    /// [`VoxelMap::new`] with another hasher for the cell table (for the benches).
    pub fn with_hasher(config: MapConfig) -> Result<Self> {
        config.validate()?;
        Ok(VoxelMap {
            config,
            cells: HashMap::default(),
            tracks: Vec::new(),
            labels: Vec::new(),
            rays: Vec::new(),
            surfaces: Vec::new(),
            min_free: Vec::new(),
            rows: Vec::new(),
            track: BodyTrack::default(),
            last_t: None,
            first_t: None,
            cloud: PointCloud::default(),
        })
    }

    fn key(&self, p: &Vector3<f64>) -> Option<u64> {
        let h = self.config.voxel;
        let half = 1i64 << (KEY_BITS - 1);
        let mut k = 0u64;
        for a in 0..3 {
            // floor(x) within (-half, half), NaN refused; the floor by a cast (exact at these
            // magnitudes) rather than libm's floor, a call on the baseline x86-64 target.
            let x = p[a] / h;
            if !(x >= (1 - half) as f64 && x < half as f64) {
                return None;
            }
            let t = x as i64;
            let i = if t as f64 > x { t - 1 } else { t };
            k = (k << KEY_BITS) | ((i + half) as u64);
        }
        Some(k)
    }

    fn center(&self, k: u64) -> Vector3<f64> {
        let h = self.config.voxel;
        let half = 1i64 << (KEY_BITS - 1);
        let mask = (1u64 << KEY_BITS) - 1;
        let c = |s: u32| (((k >> s) & mask) as i64 - half) as f64 * h + 0.5 * h;
        Vector3::new(c(2 * KEY_BITS), c(KEY_BITS), c(0))
    }

    /// Every stored cell: its centre \[m\] and kind.
    pub fn cells(&self) -> impl Iterator<Item = (Vector3<f64>, CellKind)> + '_ {
        self.cells.iter().map(|(&k, c)| (self.center(k), c.kind))
    }

    /// Stored cells (occupied, unknown).
    pub fn counts(&self) -> (usize, usize) {
        let occ = self.cells.values().filter(|c| c.kind == CellKind::Occupied).count();
        (occ, self.cells.len() - occ)
    }

    /// Bytes held by the cell table: its capacity times key, cell and control byte.
    pub fn memory_bytes(&self) -> usize {
        self.cells.capacity() * (std::mem::size_of::<(u64, Cell)>() + 1)
    }

    /// Bytes per stored cell (key, cell, hash table control byte).
    pub const CELL_BYTES: usize = std::mem::size_of::<(u64, Cell)>() + 1;

    /// The cloud of the last integration: occupied and unknown cell centres within `range` of the
    /// body, `distance_error` half a voxel diagonal, with their motion.
    pub fn cloud(&self) -> &PointCloud {
        &self.cloud
    }

    /// The kind of the cell holding `p`, if stored.
    pub fn kind_at(&self, p: &Vector3<f64>) -> Option<CellKind> {
        self.key(p).and_then(|k| self.cells.get(&k)).map(|c| c.kind)
    }

    /// The closest occupied or unknown cell centre to `p` and its distance \[m\] (through the
    /// last cloud's index; `(inf, 0)` when empty).
    pub fn closest(&self, p: &Vector3<f64>) -> (f64, Vector3<f64>) {
        self.cloud.nearest(p)
    }

    /// Fuses `frames` (one per camera, the same cameras in the same order every tick) taken at
    /// time `t` \[s\] with the robot's body `body` (backbone samples with radii, a few mm apart),
    /// and builds the cloud for the navigator.
    pub fn integrate(&mut self, frames: &[DepthFrame], body: &[BodyBall], t: f64) -> Result<IntegrateStats> {
        if !t.is_finite() {
            return Err(invalid("t", "a finite time [s]", num(t)));
        }
        let dt = match self.last_t {
            Some(t0) if t > t0 => t - t0,
            _ => 0.0,
        };
        self.last_t = Some(t);
        self.first_t.get_or_insert(t);
        let cfg = self.config.clone();
        let h = cfg.voxel;
        let mut stats = IntegrateStats::default();
        self.tracks.resize(frames.len(), Vec::new());
        self.rays.resize(frames.len(), RayCache::default());
        // The body's bounding ball: what lies farther than range + unknown_depth from it is
        // never handed to the navigator, so is not stored either.
        let (bc, br) = bounding_ball(body);
        let keep_r = br + cfg.range + cfg.unknown_depth;
        for (ci, frame) in frames.iter().enumerate() {
            let mut labels = std::mem::take(&mut self.labels);
            let mut ray_cache = std::mem::take(&mut self.rays[ci]);
            let rays = ray_cache.rays(&frame.camera);
            let mut clusters = clusters::label(frame, rays, cfg.cluster_jump, &mut labels);
            if dt > 0.0 {
                let gate = cfg.speed_bound * dt * 3.0 + 2.0 * h;
                clusters::follow(&self.tracks[ci], &mut clusters, dt, gate, 2.0 * h, cfg.speed_bound, cfg.settle, VELOCITY_GAIN);
            } else {
                clusters.iter_mut().for_each(|c| c.uncertainty = cfg.speed_bound);
            }
            // Before a whole static window has passed nothing tells motion from stillness, and a
            // centroid step is no evidence (the body hides and uncovers parts): unknown velocity.
            if self.first_t.is_some_and(|t0| t - t0 < STATIC_WINDOW) {
                clusters.iter_mut().for_each(|c| {
                    c.velocity = Vector3::zeros();
                    c.uncertainty = cfg.speed_bound;
                });
            }
            let mut surfaces = std::mem::take(&mut self.surfaces);
            self.static_test(frame, rays, &labels, &mut clusters, t, bc, keep_r, &mut surfaces);
            stats.clusters += clusters.len();
            let cam = &frame.camera;
            let w = cam.width;
            for &Surface { k, r, p, ray, key } in &surfaces {
                let c = &clusters[labels[k]];
                let v = [c.velocity.x as f32, c.velocity.y as f32, c.velocity.z as f32];
                let u = c.uncertainty as f32;
                if let Some(key) = key {
                    let mut fresh = false;
                    let cell = self.cells.entry(key).or_insert_with(|| {
                        fresh = true;
                        Cell { occ: 0.0, stamp: t as f32, born: t as f32, velocity: v, uncertainty: u, kind: CellKind::Occupied, gap: 0, gap_at: 0 }
                    });
                    // A surface measured again in a cell it occupied before has not moved by a
                    // voxel: a cluster that is new this frame (split off, or re-labelled) does not
                    // make it unknown again.
                    let kept = !fresh && cell.kind == CellKind::Occupied && c.age == 0;
                    if cell.kind != CellKind::Occupied {
                        cell.born = t as f32;
                    }
                    cell.occ = if cell.kind == CellKind::Occupied { (cell.occ + HIT).min(OCC_MAX) } else { HIT };
                    cell.kind = CellKind::Occupied;
                    cell.stamp = t as f32;
                    if !kept {
                        cell.velocity = v;
                        cell.uncertainty = u;
                    }
                    stats.hits += 1;
                }
                // The shadow's boundary: the cap at the bound, and the side walls along the rays
                // of the cluster's edge pixels.
                // Hidden depth behind this pixel: the visible front mirrored about the cluster's
                // middle plane, capped at unknown_depth. The plane lies at the nearest range plus
                // half the width across the view, grown by a pixel's footprint (the outermost
                // pixel centres lie up to a pixel inside the silhouette) and by three range-noise
                // deviations (the least range of noisy pixels may lie that far in front of the
                // surface): a bound on a sphere's centre. No voxel is added: a cell centre stands
                // for its cell within the cloud's distance_error (half a voxel diagonal).
                let footprint = r / cam.focal.min(cam.focal_y);
                let mid = c.near + 0.5 * c.width + footprint + 3.0 * cfg.range_noise;
                let depth = (2.0 * (mid - r)).clamp(h, cfg.unknown_depth);
                let (i, j) = (k % w, k / w);
                let id = labels[k];
                let edge = i == 0 || j == 0 || i + 1 == w || j + 1 == cam.height || [k - 1, k + 1, k - w, k + w].iter().any(|&m| labels[m] != id);
                let mut s = if edge { h } else { depth };
                while s <= depth + 1e-12 {
                    if let Some(key) = self.key(&(p + ray * s)) {
                        let cell = self.cells.entry(key).or_insert(Cell {
                            occ: 0.0,
                            stamp: t as f32,
                            born: t as f32,
                            velocity: v,
                            uncertainty: u,
                            kind: CellKind::Unknown,
                            gap: 0,
                            gap_at: 0,
                        });
                        if cell.kind == CellKind::Unknown {
                            cell.stamp = t as f32;
                            if c.age > 0 || cell.uncertainty >= u {
                                cell.velocity = v;
                                cell.uncertainty = u;
                            }
                        }
                        stats.unknown_written += 1;
                    }
                    s += h;
                }
            }
            self.labels = labels;
            self.rays[ci] = ray_cache;
            self.surfaces = surfaces;
            self.tracks[ci] = clusters;
        }
        // Per frame, the least free range over each pixel's 3x3 neighbourhood.
        self.min_free.resize(frames.len(), Vec::new());
        for (mf, frame) in self.min_free.iter_mut().zip(frames) {
            frame.min_free(&mut self.rows, mf);
        }
        let tau = 3f64.sqrt() * h + 3.0 * cfg.range_noise;
        let still = static_uncertainty(&cfg) as f32;
        let export_r = br + cfg.range;
        let runs = BodyRuns::new(body, BodyTrack::runs_reach(cfg.range));
        self.track.advance(body, h);
        let track = &self.track;
        // About as many points as the last cloud: no regrowth per frame.
        let mut points = Vec::with_capacity(self.cloud.points().len() + 64);
        let mut motion = Vec::with_capacity(self.cloud.points().len() + 64);
        let min_free = &self.min_free;
        let half = 1i64 << (KEY_BITS - 1);
        let mask = (1u64 << KEY_BITS) - 1;
        let center = |k: u64| {
            let c = |s: u32| (((k >> s) & mask) as i64 - half) as f64 * h + 0.5 * h;
            Vector3::new(c(2 * KEY_BITS), c(KEY_BITS), c(0))
        };
        self.cells.retain(|&key, cell| {
            if t - f64::from(cell.stamp) > cfg.persistence {
                stats.decayed += 1;
                return false;
            }
            let p = center(key);
            let fresh = cell.stamp == t as f32;
            for (frame, mf) in frames.iter().zip(min_free) {
                if let Some((k, d)) = frame.camera.project(&p) {
                    // An unknown cell behind a surface this frame sees, and not written by this
                    // frame's shadow, is superseded by it (the shadow's boundary moved with the
                    // range noise); one hidden by the body or a missing reading is kept.
                    if !fresh && cell.kind == CellKind::Unknown && matches!(frame.pixels[k], Pixel::Surface(r) if r < d) {
                        stats.superseded += 1;
                        return false;
                    }
                    if d < mf[k] - tau {
                        match cell.kind {
                            CellKind::Unknown => {
                                stats.carved += 1;
                                return false;
                            }
                            CellKind::Occupied => {
                                cell.occ -= MISS;
                                if cell.occ < 0.0 {
                                    stats.carved += 1;
                                    return false;
                                }
                            }
                        }
                    }
                }
            }
            let dc = (p - bc).norm();
            if dc > export_r {
                // Not asked this frame: its bound would not be kept up to date.
                cell.gap_at = 0;
                return true;
            }
            // Distance to the body surface: inside the tube the robot is there, so it is free.
            let reach = track.reach(&runs, &p, cfg.range, &mut cell.gap, &mut cell.gap_at);
            if reach == Reach::Inside {
                stats.body_freed += 1;
                return false;
            }
            if reach == Reach::Within {
                points.push(p);
                // A cell hit (or shadowed) over a whole static window holds a surface (or the
                // shadow of one) that has stayed in it: static, with the static test's
                // uncertainty, whatever its cluster's visible centroid did meanwhile (the body
                // passing in front of a static sphere moves that by centimetres per second).
                let stood = f64::from(cell.stamp - cell.born) >= STATIC_WINDOW;
                let (v, u) = if stood { ([0.0; 3], still) } else { (cell.velocity, cell.uncertainty) };
                motion.push(PointMotion { velocity: Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])), uncertainty: f64::from(u) });
            }
            true
        });
        stats.exported = points.len();
        self.cloud = PointCloud::with_motion(points, 0.5 * 3f64.sqrt() * h, motion)?;
        Ok(stats)
    }
}

impl<S: BuildHasher + Default> VoxelMap<S> {
    /// The static test ([`STATIC_WINDOW`]): per cluster of this frame, the share of its surface
    /// pixels (within `keep_r` of `bc`) that fall in cells occupied since `t - STATIC_WINDOW` or
    /// earlier; a cluster at or above [`STATIC_FRACTION`] gets velocity zero and a small
    /// uncertainty (and keeps them as its track for the next frame). Those pixels, in order, go
    /// into `surfaces` (what the integration then writes).
    #[allow(clippy::too_many_arguments)]
    fn static_test(
        &self,
        frame: &DepthFrame,
        rays: &[Vector3<f64>],
        labels: &[usize],
        clusters: &mut [Cluster],
        t: f64,
        bc: Vector3<f64>,
        keep_r: f64,
        surfaces: &mut Vec<Surface>,
    ) {
        let mut old = vec![0usize; clusters.len()];
        let mut all = vec![0usize; clusters.len()];
        let cam = &frame.camera;
        let before = (t - STATIC_WINDOW) as f32;
        surfaces.clear();
        for (k, px) in frame.pixels.iter().enumerate() {
            let Pixel::Surface(r) = *px else { continue };
            let ray = rays[k];
            let p = cam.origin + ray * r;
            if (p - bc).norm() > keep_r {
                continue;
            }
            all[labels[k]] += 1;
            let key = self.key(&p);
            surfaces.push(Surface { k, r, p, ray, key });
            if let Some(c) = key.and_then(|key| self.cells.get(&key)) {
                if c.kind == CellKind::Occupied && c.born <= before {
                    old[labels[k]] += 1;
                }
            }
        }
        let still = static_uncertainty(&self.config);
        for (c, (o, a)) in clusters.iter_mut().zip(old.iter().zip(&all)) {
            if *a > 0 && *o as f64 >= STATIC_FRACTION * *a as f64 {
                c.velocity = Vector3::zeros();
                c.uncertainty = still;
            }
        }
    }
}

/// A surface pixel of a frame within reach of the body: its index, range \[m\], the point it
/// measured, its unit ray and its cell's key (None: outside the key range). Found once per frame
/// by the static test and written from there.
#[derive(Debug, Clone, Copy)]
struct Surface {
    k: usize,
    r: f64,
    p: Vector3<f64>,
    ray: Vector3<f64>,
    key: Option<u64>,
}

/// The speed a surface judged static may have \[m/s\]: half a voxel over the static window.
fn static_uncertainty(cfg: &MapConfig) -> f64 {
    (0.5 * cfg.voxel / STATIC_WINDOW).min(cfg.speed_bound)
}

#[cfg(test)]
mod tests;
