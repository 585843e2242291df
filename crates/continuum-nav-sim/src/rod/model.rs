//! The quasi-static Cosserat rod of a tendon robot (Rucker and Webster 2011) and its integration
//! along arc length by fixed-step RK4.
//!
//! State along the reference arc length s (from the clamped base, s in \[0, sum L_i\]):
//! position `p` \[m\], rotation `R` (columns: the material frame d1, d2, d3 in the world), and the
//! wrench `(F, M)` \[N, N m\] (world frame, `M` about `p(s)`) that everything distal of s -- rod
//! *and* tendons -- receives from outside: the external loads beyond s. The tendons' own point
//! loads at their terminations and their distributed loads along the route are internal to that
//! system, so `(F, M)` never jumps:
//!
//! ```text
//! p' = R v,   R' = R [u]x,   F' = -f,   M' = -p' x F
//! ```
//!
//! with `f` the distributed external force (the rod's weight `rho A g`). The strains `(v, u)`
//! (body frame) follow from what the rod itself carries at s: the wrench minus the tendons that
//! cross the section (tendon k of segment i at body offset `r_k`, unit tangent `t_k = w_k/|w_k|`,
//! `w_k = v + u x r_k`, tension `tau_k`):
//!
//! ```text
//! K_se (v - e3) = R^T F - sum_k tau_k t_k,   K_bt u = R^T M - sum_k tau_k r_k x t_k
//! ```
//!
//! This is the same equilibrium as Rucker and Webster's eqs. 12-17 (their distributed tendon
//! loads and termination point loads are exactly what keeps `(F, M)` free of tendon terms); it
//! is solved for `(v, u)` by Newton at every RK stage (the 6x6 Jacobian is theirs,
//! `K + A`-blocks, symmetric positive definite for `tau >= 0`).

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use continuum_nav_core::kinematics::TENDON_ANGLES;
use continuum_nav_core::{Error, Result, Robot};

/// Standard gravity \[m/s^2\].
pub const GRAVITY: f64 = 9.80665;

/// Material of the rod: Young's modulus \[Pa\], Poisson ratio, density \[kg/m^3\], rod radius
/// \[m\] (0: each segment's body radius) and the gravity vector \[m/s^2\] (zero: none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    pub youngs_modulus: f64,
    pub poisson_ratio: f64,
    pub density: f64,
    pub rod_radius: f64,
    pub gravity: Vector3<f64>,
}

/// One segment of the rod: its reference length \[m\], stiffness diagonals and weight.
#[derive(Debug, Clone, Copy, PartialEq)]
struct SegmentRod {
    length: f64,
    /// diag(G A, G A, E A) \[N\].
    kse: Vector3<f64>,
    /// diag(E I, E I, G J) \[N m^2\].
    kbt: Vector3<f64>,
    /// Weight per unit reference length, world frame \[N/m\].
    weight: Vector3<f64>,
}

/// The rod and its 3N tendons.
#[derive(Debug, Clone, PartialEq)]
pub struct RodModel {
    segs: Vec<SegmentRod>,
    /// Body-frame offset of tendon k (order of q) \[m\].
    offsets: Vec<Vector3<f64>>,
    /// RK4 steps per segment.
    steps: usize,
    /// External point load at the tip (world frame) \[N\], \[N m\]: zero in the plant, set by the
    /// closed-form checks.
    pub tip_force: Vector3<f64>,
    pub tip_moment: Vector3<f64>,
}

/// Integration state at one arc length.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodState {
    pub p: Vector3<f64>,
    pub r: Matrix3<f64>,
    pub f: Vector3<f64>,
    pub m: Vector3<f64>,
}

impl RodState {
    fn axpy(&self, h: f64, d: &RodState) -> RodState {
        RodState { p: self.p + d.p * h, r: self.r + d.r * h, f: self.f + d.f * h, m: self.m + d.m * h }
    }
}

/// The rod at one RK4 node: position \[m\], its derivative `p' = R v` along the reference arc
/// length, and the rotation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Node {
    pub p: Vector3<f64>,
    pub dp: Vector3<f64>,
    pub r: Matrix3<f64>,
}

/// What one integration from the base produced.
#[derive(Debug, Clone, PartialEq)]
pub struct Integration {
    /// State at the tip.
    pub tip: RodState,
    /// `lengths[m * 3N + k]`: length of tendon k's path within segment m \[m\] (0 where it does not
    /// run).
    pub lengths: Vec<f64>,
    /// Per segment, the S+1 nodes of its steps (only when asked for).
    pub nodes: Vec<Vec<Node>>,
    /// Strains `(v, u)` at the base (a warm start for the next integration).
    pub base_strains: Vector6<f64>,
}

fn skew(a: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -a.z, a.y, a.z, 0.0, -a.x, -a.y, a.x, 0.0)
}

impl RodModel {
    /// The rod of `robot` in `material`, integrated with `steps` RK4 steps per segment.
    pub fn new(robot: &Robot, material: &Material, steps: usize) -> Result<Self> {
        let bad = |name: &str, expected: &str, got: String| Error::InvalidArgument { name: name.into(), expected: expected.into(), got };
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(material.youngs_modulus) {
            return Err(bad("plant.youngs_modulus", "a positive finite number [Pa]", material.youngs_modulus.to_string()));
        }
        if !(material.poisson_ratio.is_finite() && (0.0..=0.5).contains(&material.poisson_ratio)) {
            return Err(bad("plant.poisson_ratio", "a number in [0, 0.5]", material.poisson_ratio.to_string()));
        }
        if !ok(material.density) {
            return Err(bad("plant.density", "a positive finite number [kg/m^3]", material.density.to_string()));
        }
        if !(material.rod_radius.is_finite() && material.rod_radius >= 0.0) {
            return Err(bad("plant.rod_radius", "a non-negative finite number [m]", material.rod_radius.to_string()));
        }
        if !material.gravity.iter().all(|g| g.is_finite()) {
            return Err(bad("plant.gravity", "a finite gravity vector [m/s^2]", format!("{:?}", material.gravity)));
        }
        if !(1..=1000).contains(&steps) {
            return Err(bad("plant.elements_per_segment", "a count in [1, 1000] (RK4 steps per segment)", steps.to_string()));
        }
        let e = material.youngs_modulus;
        let g = e / (2.0 * (1.0 + material.poisson_ratio));
        let mut segs = Vec::new();
        let mut offsets = Vec::new();
        for (i, s) in robot.segments().iter().enumerate() {
            let rad = if material.rod_radius > 0.0 { material.rod_radius } else { s.radius };
            if !ok(rad) {
                return Err(bad(&format!("segments[{i}].radius"), "a positive rod radius (or plant.rod_radius > 0)", rad.to_string()));
            }
            let area = std::f64::consts::PI * rad * rad;
            let inertia = 0.25 * area * rad * rad;
            segs.push(SegmentRod {
                length: s.length,
                kse: Vector3::new(g * area, g * area, e * area),
                kbt: Vector3::new(e * inertia, e * inertia, g * 2.0 * inertia),
                weight: material.gravity * (material.density * area),
            });
            for t in TENDON_ANGLES {
                offsets.push(Vector3::new(s.tendon_offset * t.cos(), s.tendon_offset * t.sin(), 0.0));
            }
        }
        Ok(RodModel { segs, offsets, steps, tip_force: Vector3::zeros(), tip_moment: Vector3::zeros() })
    }

    pub fn n_segments(&self) -> usize {
        self.segs.len()
    }

    pub fn n_tendons(&self) -> usize {
        self.offsets.len()
    }

    /// RK4 steps per segment.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// Reference length of segment i \[m\].
    pub fn length(&self, i: usize) -> f64 {
        self.segs[i].length
    }

    /// Total reference length \[m\].
    pub fn total_length(&self) -> f64 {
        self.segs.iter().map(|s| s.length).sum()
    }

    /// Bending stiffness E I of segment i \[N m^2\].
    pub fn bending_stiffness(&self, i: usize) -> f64 {
        self.segs[i].kbt.x
    }

    /// Axial stiffness E A of segment i \[N\].
    pub fn axial_stiffness(&self, i: usize) -> f64 {
        self.segs[i].kse.z
    }

    /// Weight per unit length of segment i (world) \[N/m\].
    pub fn weight(&self, i: usize) -> Vector3<f64> {
        self.segs[i].weight
    }

    /// Strains `(v, u)` of segment `seg` carrying the body-frame wrench `(nb, mb)` with tensions
    /// `tau` on the tendons that cross it; Newton from `guess`, and `|w_k|` (the tendon path's
    /// stretch ds_k/ds) of every tendon k (0 for those that do not cross).
    fn strains(&self, seg: usize, nb: &Vector3<f64>, mb: &Vector3<f64>, tau: &[f64], guess: &mut Vector6<f64>, stretch: &mut [f64]) -> Result<()> {
        let s = &self.segs[seg];
        let first = 3 * seg;
        let mut converged = false;
        for _ in 0..30 {
            let v = Vector3::new(guess[0], guess[1], guess[2]);
            let u = Vector3::new(guess[3], guess[4], guess[5]);
            let mut g1 = s.kse.component_mul(&(v - Vector3::z())) - nb;
            let mut g2 = s.kbt.component_mul(&u) - mb;
            let mut j = Matrix6::zeros();
            for a in 0..3 {
                j[(a, a)] = s.kse[a];
                j[(a + 3, a + 3)] = s.kbt[a];
            }
            for (k, r) in self.offsets.iter().enumerate().skip(first) {
                let t = tau[k];
                if t == 0.0 {
                    continue;
                }
                let w = v + u.cross(r);
                let nw = w.norm();
                let th = w / nw;
                g1 += th * t;
                g2 += r.cross(&th) * t;
                let p = (Matrix3::identity() - th * th.transpose()) * (t / nw);
                let rx = skew(r);
                let a12 = -p * rx;
                let a21 = rx * p;
                let a22 = -rx * p * rx;
                for a in 0..3 {
                    for b in 0..3 {
                        j[(a, b)] += p[(a, b)];
                        j[(a, b + 3)] += a12[(a, b)];
                        j[(a + 3, b)] += a21[(a, b)];
                        j[(a + 3, b + 3)] += a22[(a, b)];
                    }
                }
            }
            let g = Vector6::new(g1.x, g1.y, g1.z, g2.x, g2.y, g2.z);
            let Some(ch) = j.cholesky() else { break };
            let d = ch.solve(&(-g));
            *guess += d;
            let lu = s.length;
            if d.fixed_rows::<3>(0).amax() < 1e-14 && d.fixed_rows::<3>(3).amax() * lu < 1e-14 {
                converged = true;
                break;
            }
        }
        if !converged || !guess.iter().all(|x| x.is_finite()) {
            return Err(Error::Numerical(format!(
                "plant: the rod's strains did not converge in segment {seg} (wrench {:.3e} N, {:.3e} N m): tensions or loads beyond the rod",
                nb.norm(),
                mb.norm()
            )));
        }
        let v = Vector3::new(guess[0], guess[1], guess[2]);
        let u = Vector3::new(guess[3], guess[4], guess[5]);
        for (k, r) in self.offsets.iter().enumerate() {
            stretch[k] = if k >= first { (v + u.cross(r)).norm() } else { 0.0 };
        }
        Ok(())
    }

    /// Derivative of the state in segment `seg`.
    fn deriv(&self, seg: usize, x: &RodState, tau: &[f64], guess: &mut Vector6<f64>, stretch: &mut [f64]) -> Result<RodState> {
        let nb = x.r.transpose() * x.f;
        let mb = x.r.transpose() * x.m;
        self.strains(seg, &nb, &mb, tau, guess, stretch)?;
        let v = Vector3::new(guess[0], guess[1], guess[2]);
        let u = Vector3::new(guess[3], guess[4], guess[5]);
        let dp = x.r * v;
        Ok(RodState { p: dp, r: x.r * skew(&u), f: -self.segs[seg].weight, m: -dp.cross(&x.f) })
    }

    /// Integrates from the clamped base (p = 0, R = I) with the base wrench `(f0, m0)` and
    /// tendon tensions `tau` (3N) \[N\]; `nodes`: keep every step's `(p, p')`. `guess`: strains
    /// at the base to start Newton from.
    pub fn integrate(&self, f0: Vector3<f64>, m0: Vector3<f64>, tau: &[f64], guess: &Vector6<f64>, nodes: bool) -> Result<Integration> {
        let nt = self.n_tendons();
        let mut x = RodState { p: Vector3::zeros(), r: Matrix3::identity(), f: f0, m: m0 };
        let mut lengths = vec![0.0; self.n_segments() * nt];
        let mut out_nodes = Vec::new();
        let mut k = [vec![0.0; nt], vec![0.0; nt], vec![0.0; nt], vec![0.0; nt]];
        let mut g = *guess;
        let mut base_strains = g;
        for seg in 0..self.n_segments() {
            let h = self.segs[seg].length / self.steps as f64;
            let mut seg_nodes = Vec::new();
            for step in 0..self.steps {
                let d1 = self.deriv(seg, &x, tau, &mut g, &mut k[0])?;
                if seg == 0 && step == 0 {
                    base_strains = g;
                }
                if nodes {
                    seg_nodes.push(Node { p: x.p, dp: d1.p, r: x.r });
                }
                let mut g2 = g;
                let d2 = self.deriv(seg, &x.axpy(0.5 * h, &d1), tau, &mut g2, &mut k[1])?;
                let d3 = self.deriv(seg, &x.axpy(0.5 * h, &d2), tau, &mut g2, &mut k[2])?;
                let d4 = self.deriv(seg, &x.axpy(h, &d3), tau, &mut g2, &mut k[3])?;
                let w = h / 6.0;
                x = RodState {
                    p: x.p + (d1.p + (d2.p + d3.p) * 2.0 + d4.p) * w,
                    r: x.r + (d1.r + (d2.r + d3.r) * 2.0 + d4.r) * w,
                    f: x.f + (d1.f + (d2.f + d3.f) * 2.0 + d4.f) * w,
                    m: x.m + (d1.m + (d2.m + d3.m) * 2.0 + d4.m) * w,
                };
                for t in 3 * seg..nt {
                    lengths[seg * nt + t] += w * (k[0][t] + 2.0 * (k[1][t] + k[2][t]) + k[3][t]);
                }
                // The next step starts from the end of this one: its strains are those of stage 4.
                g = g2;
            }
            if nodes {
                // The segment's last node, with its own (one-sided) tangent: the strains jump at a
                // segment boundary where tendons end.
                let mut gl = g;
                let d = self.deriv(seg, &x, tau, &mut gl, &mut k[0])?;
                seg_nodes.push(Node { p: x.p, dp: d.p, r: x.r });
                out_nodes.push(seg_nodes);
            }
        }
        if !(x.p.iter().chain(x.f.iter()).chain(x.m.iter()).all(|v| v.is_finite())) {
            return Err(Error::Numerical("plant: the rod integration gave a non-finite state".into()));
        }
        Ok(Integration { tip: x, lengths, nodes: out_nodes, base_strains })
    }
}
