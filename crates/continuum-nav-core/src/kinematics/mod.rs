//! Constant-curvature kinematics of N tendon-driven segments (section 11.2.1).
//!
//! Conventions (docs/design.md): `q[3i+j]` is the deviation of tendon j of segment i from its nominal
//! length `L_i`; tendon j sits at angle `t_j = 2*pi*j/3` from the segment frame's x axis. Each
//! segment is parameterised by its bend vector `(bx, by) = theta*(cos phi, sin phi)` and arc length
//! `s`, which are *linear* in q. Poses are written in functions of `u = theta^2` evaluated by series
//! near the straight configuration, so poses and Jacobians are exact and smooth through theta = 0.

use nalgebra::{Matrix3, Vector3};

mod arc;

use arc::shape_values;
pub use arc::{arc_pose, ArcPose};

use crate::error::{check_at_most, check_finite, check_len, invalid, num, Error, Result};

/// Shortest segment length \[m\] (0.1 mm).
pub const MIN_LENGTH: f64 = 1e-4;
/// Longest segment length, tendon offset and body radius \[m\].
pub const MAX_LENGTH: f64 = 100.0;
/// Smallest tendon offset \[m\] (1 um): the bend is the tendon difference over the offset, so a
/// vanishing (or subnormal) offset makes every pose non-finite.
pub const MIN_TENDON_OFFSET: f64 = 1e-6;

/// Tendon angles in the segment frame: `t_j = 2*pi*j/3`.
pub const TENDON_ANGLES: [f64; 3] = [0.0, 2.0 * std::f64::consts::PI / 3.0, 4.0 * std::f64::consts::PI / 3.0];

/// Physical parameters of one segment (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(deny_unknown_fields))]
pub struct Segment {
    /// Nominal (rest) length `L_i` of the backbone and of every tendon \[m\].
    pub length: f64,
    /// Distance `d_i` of the tendons from the backbone \[m\].
    pub tendon_offset: f64,
    /// Body radius used for clearance \[m\].
    pub radius: f64,
    /// Lower limit of each tendon deviation \[m\] (negative: shortening).
    pub tendon_min: f64,
    /// Upper limit of each tendon deviation \[m\].
    pub tendon_max: f64,
    /// Largest tendon rate magnitude \[m/s\].
    pub rate_max: f64,
}

impl Segment {
    /// A segment with the default limits: deviations within +-15 % of `length`, rates up to
    /// 20 % of `length` per second.
    pub fn new(length: f64, tendon_offset: f64, radius: f64) -> Self {
        Segment { length, tendon_offset, radius, tendon_min: -0.15 * length, tendon_max: 0.15 * length, rate_max: 0.2 * length }
    }

    fn validate(&self, i: usize) -> Result<()> {
        let name = |f: &str| format!("segments[{i}].{f}");
        let pos = |f: &str, v: f64| -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(invalid(&name(f), "a positive finite number", num(v)))
            }
        };
        // The length first: the default limits and rate derive from it, so a bad length is
        // reported as itself, not as the rate_max it implies.
        pos("length", self.length)?;
        if self.length < MIN_LENGTH {
            return Err(invalid(&name("length"), format!("at least {MIN_LENGTH:e} m"), num(self.length)));
        }
        pos("tendon_offset", self.tendon_offset)?;
        pos("rate_max", self.rate_max)?;
        if !(self.radius.is_finite() && self.radius >= 0.0) {
            return Err(invalid(&name("radius"), "a non-negative finite number", self.radius));
        }
        if self.tendon_offset < MIN_TENDON_OFFSET {
            return Err(invalid(&name("tendon_offset"), format!("at least {MIN_TENDON_OFFSET:e} m"), num(self.tendon_offset)));
        }
        for (f, v) in [("length", self.length), ("tendon_offset", self.tendon_offset), ("radius", self.radius)] {
            check_at_most(&name(f), v, MAX_LENGTH)?;
        }
        // Rates beyond 1000 lengths per second are no actuator: bounds dt * u.
        check_at_most(&name("rate_max"), self.rate_max, 1e3 * self.length)?;
        if !(self.tendon_min.is_finite() && self.tendon_max.is_finite() && self.tendon_min <= 0.0 && self.tendon_max >= 0.0) {
            return Err(invalid(
                &name("tendon_min/tendon_max"),
                "finite limits with tendon_min <= 0 <= tendon_max",
                format!("[{}, {}]", self.tendon_min, self.tendon_max),
            ));
        }
        if self.tendon_min <= -self.length {
            return Err(invalid(&name("tendon_min"), format!("greater than -length = {}", -self.length), self.tendon_min));
        }
        if self.tendon_max > self.length {
            return Err(invalid(&name("tendon_max"), format!("at most length = {} (a tendon at most doubles)", self.length), self.tendon_max));
        }
        Ok(())
    }

    /// Constant map `d(bx, by, s)/d(q_i0, q_i1, q_i2)` of this segment (rows bx, by, s).
    pub fn bend_map(&self) -> Matrix3<f64> {
        let g = -2.0 / (3.0 * self.tendon_offset);
        let mut m = Matrix3::zeros();
        for (j, t) in TENDON_ANGLES.iter().enumerate() {
            m[(0, j)] = g * t.cos();
            m[(1, j)] = g * t.sin();
            m[(2, j)] = 1.0 / 3.0;
        }
        m
    }
}

/// Configuration of one segment, `k_i = [kappa, phi, s]` of the chapter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// Curvature \[1/m\].
    pub kappa: f64,
    /// Bending-plane angle \[rad\], 0 when straight.
    pub phi: f64,
    /// Arc length \[m\].
    pub s: f64,
}

/// A rigid transform: rotation `r` and position `p` (world from body).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub r: Matrix3<f64>,
    pub p: Vector3<f64>,
}

impl Pose {
    pub fn identity() -> Self {
        Pose { r: Matrix3::identity(), p: Vector3::zeros() }
    }
    /// `self * other`.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose { r: self.r * other.r, p: self.p + self.r * other.p }
    }
    /// Backbone tangent: the third column of R.
    pub fn tangent(&self) -> Vector3<f64> {
        self.r.column(2).into_owned()
    }
    /// Row-major 4x4 homogeneous matrix.
    pub fn to_matrix(&self) -> [[f64; 4]; 4] {
        let mut m = [[0.0; 4]; 4];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] = self.r[(i, j)];
            }
            m[i][3] = self.p[i];
        }
        m[3][3] = 1.0;
        m
    }
}

/// A multi-segment robot: the segments from base to tip.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    segments: Vec<Segment>,
    maps: Vec<Matrix3<f64>>,
}

/// Body point on segment `seg` (0-based) at fraction `xi` in [0, 1].
#[derive(Debug, Clone, Copy)]
struct BodyPoint {
    seg: usize,
    xi: f64,
}

/// Everything of a tendon state that every body-point query shares: per-segment arcs with their
/// derivatives and the world frame at the base of each segment. Build it once per q, then query
/// as many sigmas as needed.
#[derive(Debug, Clone)]
pub struct Frames {
    /// (bx, by, s) of each segment.
    pub params: Vec<Vector3<f64>>,
    /// Full-segment arcs (xi = 1).
    arcs: Vec<ArcPose>,
    /// World pose of the base of each segment, plus the end effector at index N.
    bases: Vec<Pose>,
    /// Whether `arcs` carry their derivatives.
    derivatives: bool,
}

/// Most segments a robot may have: bounds every allocation that grows with N (the EKF's
/// covariance is 3N x 3N).
pub const MAX_SEGMENTS: usize = 100;

impl Robot {
    /// Builds a robot from its segments, base first.
    pub fn new(segments: Vec<Segment>) -> Result<Self> {
        if segments.is_empty() {
            return Err(invalid("segments", "at least one segment", 0));
        }
        if segments.len() > MAX_SEGMENTS {
            return Err(invalid("segments", format!("at most {MAX_SEGMENTS} segments"), segments.len()));
        }
        for (i, s) in segments.iter().enumerate() {
            s.validate(i)?;
        }
        let maps = segments.iter().map(Segment::bend_map).collect();
        Ok(Robot { segments, maps })
    }

    /// N identical segments with the default limits of [`Segment::new`].
    pub fn uniform(n: usize, length: f64, tendon_offset: f64, radius: f64) -> Result<Self> {
        if n == 0 {
            return Err(invalid("segments", "a positive number of segments", 0));
        }
        if n > MAX_SEGMENTS {
            return Err(invalid("segments", format!("at most {MAX_SEGMENTS} segments"), n));
        }
        Robot::new(vec![Segment::new(length, tendon_offset, radius); n])
    }

    /// The chapter's robot: 3 segments of 0.1 m, d = 0.01 m, body radius 0.012 m.
    pub fn default_robot() -> Self {
        Robot::uniform(3, 0.1, 0.01, 0.012).expect("default parameters are valid")
    }

    pub fn segments(&self) -> &[Segment] {
        &self.segments
    }
    pub fn n_segments(&self) -> usize {
        self.segments.len()
    }
    /// Size of the actuator state, 3N.
    pub fn n_tendons(&self) -> usize {
        3 * self.segments.len()
    }
    /// Constant `d(bx, by, s)/dq_i` of segment i.
    pub fn bend_map(&self, i: usize) -> &Matrix3<f64> {
        &self.maps[i]
    }
    /// Total nominal length \[m\].
    pub fn total_length(&self) -> f64 {
        self.segments.iter().map(|s| s.length).sum()
    }

    /// Checks a tendon state: 3N finite values, each deviation in `(-length, length]` of its
    /// segment (every tendon between zero and twice its nominal length: the model's domain, wider
    /// than the tendon limits, and where every pose and Jacobian is finite), giving positive arc
    /// lengths.
    pub fn check_q(&self, name: &str, q: &[f64]) -> Result<()> {
        check_len(name, q, self.n_tendons())?;
        check_finite(name, q)?;
        for (k, v) in q.iter().enumerate() {
            let l = self.segments[k / 3].length;
            if !(*v > -l && *v <= l) {
                return Err(invalid(
                    name,
                    format!("tendon deviations within (-length, length] = (-{l}, {l}] of their segment"),
                    format!("{} at index {k}", num(*v)),
                ));
            }
        }
        for (i, seg) in self.segments.iter().enumerate() {
            let s = seg.length + (q[3 * i] + q[3 * i + 1] + q[3 * i + 2]) / 3.0;
            if s <= 0.0 {
                return Err(invalid(name, format!("tendon deviations of segment {i} with mean above -length"), s - seg.length));
            }
        }
        Ok(())
    }

    /// Checks a body coordinate sigma in [0, N].
    pub fn check_sigma(&self, name: &str, sigma: f64) -> Result<()> {
        let n = self.n_segments() as f64;
        if sigma.is_finite() && (0.0..=n).contains(&sigma) {
            Ok(())
        } else {
            Err(invalid(name, format!("a body coordinate in [0, {n}]"), sigma))
        }
    }

    fn body_point(&self, sigma: f64) -> BodyPoint {
        let n = self.n_segments();
        // `as usize` truncates and saturates (negative and NaN to 0): floor for every sigma,
        // without a libm call.
        let seg = (sigma as usize).min(n - 1);
        BodyPoint { seg, xi: (sigma - seg as f64).clamp(0.0, 1.0) }
    }

    /// (bx, by, s) of segment i.
    pub fn bend_params(&self, q: &[f64], i: usize) -> Vector3<f64> {
        let qi = Vector3::new(q[3 * i], q[3 * i + 1], q[3 * i + 2]);
        let mut v = self.maps[i] * qi;
        v[2] += self.segments[i].length;
        v
    }

    /// Configuration `[kappa, phi, s]` of every segment.
    pub fn config(&self, q: &[f64]) -> Result<Vec<Config>> {
        self.check_q("q", q)?;
        Ok((0..self.n_segments())
            .map(|i| {
                let b = self.bend_params(q, i);
                let theta = b[0].hypot(b[1]);
                let phi = if theta > 0.0 { b[1].atan2(b[0]) } else { 0.0 };
                Config { kappa: theta / b[2], phi, s: b[2] }
            })
            .collect())
    }

    /// Tendon deviations that realise `config`, the inverse of [`Robot::config`]: each tendon has
    /// length `s (1 - kappa d cos(t_j - phi))`.
    pub fn tendons(&self, config: &[Config]) -> Result<Vec<f64>> {
        if config.len() != self.n_segments() {
            return Err(invalid("config", format!("{} rows [kappa, phi, s]", self.n_segments()), config.len()));
        }
        let mut q = Vec::with_capacity(self.n_tendons());
        for (i, (c, seg)) in config.iter().zip(&self.segments).enumerate() {
            if !(c.kappa.is_finite() && c.phi.is_finite() && c.s.is_finite()) {
                return Err(invalid(&format!("config[{i}]"), "finite numbers", format!("[{}, {}, {}]", c.kappa, c.phi, c.s)));
            }
            if c.s <= 0.0 {
                return Err(invalid(&format!("config[{i}].s"), "a positive arc length", c.s));
            }
            let theta = c.kappa * c.s;
            for t in TENDON_ANGLES {
                q.push(c.s - seg.length - theta * seg.tendon_offset * (t - c.phi).cos());
            }
        }
        // A configuration beyond the model's domain (a tendon slack past zero length or over
        // twice its length, or an overflow) is rejected rather than returned.
        self.check_q("config", &q).map_err(|e| match e {
            Error::InvalidArgument { got, .. } => invalid("config", "a configuration whose tendon deviations lie within (-length, length]", got),
            other => other,
        })?;
        Ok(q)
    }

    /// Shared per-state data for body-point queries. `q` must have been checked.
    pub fn frames(&self, q: &[f64], with_derivatives: bool) -> Frames {
        let n = self.n_segments();
        let mut params = Vec::with_capacity(n);
        let mut arcs = Vec::with_capacity(n);
        let mut bases = Vec::with_capacity(n + 1);
        let mut base = Pose::identity();
        for i in 0..n {
            let b = self.bend_params(q, i);
            let arc = arc_pose(b[0], b[1], b[2], with_derivatives);
            bases.push(base);
            base = base.compose(&arc.pose);
            params.push(b);
            arcs.push(arc);
        }
        bases.push(base);
        Frames { params, arcs, bases, derivatives: with_derivatives }
    }

    /// Pose of body point sigma (unchecked sigma, clamped into [0, N]).
    /// Position of body point sigma (unchecked sigma, clamped into [0, N]): the `p` of
    /// [`Robot::pose_at`], bit for bit, without the rotation.
    pub fn position_at(&self, frames: &Frames, sigma: f64) -> Vector3<f64> {
        let bp = self.body_point(sigma);
        let b = frames.params[bp.seg];
        let (bx, by, s) = (bp.xi * b[0], bp.xi * b[1], bp.xi * b[2]);
        let (f1, f2) = shape_values(bx * bx + by * by);
        let local = Vector3::new(s * f1 * bx, s * f1 * by, s * f2);
        let base = &frames.bases[bp.seg];
        base.p + base.r * local
    }

    pub fn pose_at(&self, frames: &Frames, sigma: f64) -> Pose {
        let bp = self.body_point(sigma);
        let b = frames.params[bp.seg];
        let local = arc_pose(bp.xi * b[0], bp.xi * b[1], bp.xi * b[2], false);
        frames.bases[bp.seg].compose(&local.pose)
    }

    /// Pose and position Jacobian `dp/dq` (3 x 3N, written row-major into `jac`) of body point
    /// sigma.
    pub fn pose_jacobian_at(&self, frames: &Frames, sigma: f64, jac: &mut [f64]) -> Pose {
        let n3 = self.n_tendons();
        debug_assert_eq!(jac.len(), 3 * n3);
        let bp = self.body_point(sigma);
        let b = frames.params[bp.seg];
        // A segment tip reuses the whole-segment arc when the frames carry derivatives.
        let local = if bp.xi == 1.0 && frames.derivatives { frames.arcs[bp.seg] } else { arc_pose(bp.xi * b[0], bp.xi * b[1], bp.xi * b[2], true) };
        let base = &frames.bases[bp.seg];
        let pose = base.compose(&local.pose);
        jac.iter_mut().for_each(|v| *v = 0.0);
        let mut put = |seg: usize, block: &Matrix3<f64>| {
            for r in 0..3 {
                for c in 0..3 {
                    jac[r * n3 + 3 * seg + c] = block[(r, c)];
                }
            }
        };
        // Own segment: the local arc scales with xi, d(bx', by', s')/dq = xi * M.
        put(bp.seg, &(base.r * local.dp * self.maps[bp.seg] * bp.xi));
        // Earlier segments: moving segment i moves and turns everything after its tip.
        for i in 0..bp.seg {
            let tip = &frames.bases[i + 1];
            let rel = tip.r.transpose() * (pose.p - tip.p);
            let arc = &frames.arcs[i];
            let mut d = arc.dp;
            for k in 0..2 {
                let col = arc.dr[k] * rel;
                for r in 0..3 {
                    d[(r, k)] += col[r];
                }
            }
            put(i, &(frames.bases[i].r * d * self.maps[i]));
        }
        pose
    }

    /// Pose of body point sigma.
    pub fn pose(&self, q: &[f64], sigma: f64) -> Result<Pose> {
        self.check_q("q", q)?;
        self.check_sigma("sigma", sigma)?;
        Ok(self.pose_at(&self.frames(q, false), sigma))
    }

    /// Position Jacobian `dp/dq` (3 x 3N row-major) of body point sigma.
    pub fn jacobian(&self, q: &[f64], sigma: f64) -> Result<Vec<f64>> {
        self.check_q("q", q)?;
        self.check_sigma("sigma", sigma)?;
        let mut jac = vec![0.0; 3 * self.n_tendons()];
        self.pose_jacobian_at(&self.frames(q, true), sigma, &mut jac);
        Ok(jac)
    }

    /// Tip position of every segment.
    pub fn tips(&self, q: &[f64]) -> Result<Vec<Vector3<f64>>> {
        self.check_q("q", q)?;
        let f = self.frames(q, false);
        Ok(f.bases[1..].iter().map(|p| p.p).collect())
    }

    /// Tip positions from prebuilt frames.
    pub fn tips_from(&self, frames: &Frames) -> Vec<Vector3<f64>> {
        frames.bases[1..].iter().map(|p| p.p).collect()
    }

    /// Body coordinates of `per_segment` evenly spaced points on each segment plus the base:
    /// `N * per_segment + 1` values from 0 to N.
    pub fn backbone_sigmas(&self, per_segment: usize) -> Vec<f64> {
        let m = self.n_segments() * per_segment.max(1);
        let n = self.n_segments() as f64;
        (0..=m).map(|k| n * k as f64 / m as f64).collect()
    }

    /// Lengths of the segments' arcs, `s_i`.
    pub fn arc_lengths(&self, q: &[f64]) -> Vec<f64> {
        (0..self.n_segments()).map(|i| self.bend_params(q, i)[2]).collect()
    }

    /// Clamps a tendon state into the tendon limits, in place.
    pub fn clamp_to_limits(&self, q: &mut [f64]) {
        for (i, seg) in self.segments.iter().enumerate() {
            for v in &mut q[3 * i..3 * i + 3] {
                *v = v.clamp(seg.tendon_min, seg.tendon_max);
            }
        }
    }

    /// Body radius at sigma.
    pub fn radius_at(&self, sigma: f64) -> f64 {
        self.segments[self.body_point(sigma).seg].radius
    }

    /// Tendon deviations of segment `i` whose arc, started at the frame `base`, ends at the world
    /// point `target`: the closed-form single-arc inverse kinematics (theta in [0, pi)). Used to
    /// initialise a segment that joins the estimate.
    pub fn arc_through(&self, base: &Pose, i: usize, target: &Vector3<f64>) -> [f64; 3] {
        let local = base.r.transpose() * (target - base.p);
        let rho = local[0].hypot(local[1]);
        let dist = local.norm();
        let theta = 2.0 * rho.atan2(local[2]);
        let phi = if rho > 0.0 { local[1].atan2(local[0]) } else { 0.0 };
        let half = 0.5 * theta;
        // chord = s * sin(theta/2) / (theta/2)
        let s = if half.abs() < 1e-8 { dist } else { dist * half / half.sin() };
        let seg = &self.segments[i];
        let mut q = [0.0; 3];
        for (j, t) in TENDON_ANGLES.iter().enumerate() {
            q[j] = (s - seg.length - theta * seg.tendon_offset * (t - phi).cos()).clamp(seg.tendon_min, seg.tendon_max);
        }
        q
    }
}

impl Frames {
    /// World pose at the base of segment i (i = N: end effector).
    pub fn base(&self, i: usize) -> &Pose {
        &self.bases[i]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_robot_is_along_z() {
        let r = Robot::default_robot();
        let q = vec![0.0; 9];
        let p = r.pose(&q, 3.0).unwrap();
        assert!((p.p - Vector3::new(0.0, 0.0, 0.3)).norm() < 1e-15);
        assert!((p.r - Matrix3::identity()).norm() < 1e-15);
    }

    #[test]
    fn shortening_tendon_zero_bends_toward_plus_x() {
        let r = Robot::uniform(1, 0.1, 0.01, 0.01).unwrap();
        let p = r.pose(&[-0.005, 0.0025, 0.0025], 1.0).unwrap();
        assert!(p.p[0] > 0.0 && p.p[1].abs() < 1e-15);
    }

    #[test]
    fn bad_inputs_are_named() {
        let r = Robot::default_robot();
        let e = r.pose(&[0.0; 8], 1.0).unwrap_err().to_string();
        assert!(e.starts_with("q:"), "{e}");
        let e = r.pose(&[0.0; 9], 3.5).unwrap_err().to_string();
        assert!(e.starts_with("sigma:"), "{e}");
        let e = Robot::uniform(2, -1.0, 0.01, 0.01).unwrap_err().to_string();
        assert!(e.contains("length"), "{e}");
    }
}
