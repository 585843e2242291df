//! The artificial vector fields of section 11.3: attraction at the tip (eq. 11.11), electric
//! repulsion on points subjected to potentials (eq. 11.12) and the magnetic force of a backbone
//! current on its shadow current (eqs. 11.18, 11.20, 11.26).

use nalgebra::Vector3;

use crate::error::{check_non_negative, check_positive, invalid, Result};

/// Checks the arguments of [`electric`]: `rho` a clearance (not NaN; below [`MIN_DISTANCE`] it
/// counts as that), `eta` in [0, 1e6], `rho0` in (0, 1e6], `max_speed` positive (inf: no cap).
pub fn check_electric(rho: f64, eta: f64, rho0: f64, max_speed: f64) -> Result<()> {
    if rho.is_nan() {
        return Err(invalid("rho", "a clearance [m]", rho));
    }
    check_non_negative("eta", eta)?;
    check_positive("rho0", rho0)?;
    if !(max_speed > 0.0) {
        return Err(invalid("max_speed", "a positive speed [m/s] (inf: no cap)", max_speed));
    }
    Ok(())
}

/// Checks the scalars of [`magnetic`]: `c` in [0, 1e6], `rb` in (0, 1e6], `collinear_tol` in [0, 1e6].
pub fn check_magnetic(c: f64, rb: f64, collinear_tol: f64) -> Result<()> {
    check_non_negative("c", c)?;
    check_positive("rb", rb)?;
    check_non_negative("collinear_tol", collinear_tol)
}

/// Scales `v` down to at most `max` in norm.
pub fn saturate(v: Vector3<f64>, max: f64) -> Vector3<f64> {
    let n = v.norm();
    if n > max && n > 0.0 {
        v * (max / n)
    } else {
        v
    }
}

/// Attractive tip velocity `-k (p - p_goal)` (eq. 11.11), plus an optional feed-forward of the
/// goal's own velocity, saturated at `max_speed`.
pub fn attractive(p_tip: &Vector3<f64>, goal: &Vector3<f64>, goal_velocity: &Vector3<f64>, k: f64, max_speed: f64) -> Vector3<f64> {
    saturate(-(p_tip - goal) * k + goal_velocity, max_speed)
}

/// Clearances below this are treated as this (the fields diverge at contact).
pub const MIN_DISTANCE: f64 = 1e-4;

/// Electric repulsion magnitude `eta (1/rho - 1/rho0) / rho^2` of eq. 11.12 (0 beyond rho0).
pub fn electric_magnitude(rho: f64, eta: f64, rho0: f64) -> f64 {
    let rho = rho.max(MIN_DISTANCE);
    if rho < rho0 {
        eta * (1.0 / rho - 1.0 / rho0) / (rho * rho)
    } else {
        0.0
    }
}

/// Electric repulsive velocity of eq. 11.12 at a PSP whose clearance is `rho`, pushing along
/// `away` (the unit gradient of rho, pointing from the obstacle to the point).
pub fn electric(rho: f64, away: &Vector3<f64>, eta: f64, rho0: f64, max_speed: f64) -> Vector3<f64> {
    saturate(away * electric_magnitude(rho, eta, rho0), max_speed)
}

/// Influence function of eq. 11.26: `(1/|r| - 1/r_b) / |r|^2` inside r_b, else 0.
pub fn magnetic_influence(r: f64, rb: f64) -> f64 {
    let r = r.max(MIN_DISTANCE);
    if r < rb {
        (1.0 / r - 1.0 / rb) / (r * r)
    } else {
        0.0
    }
}

/// The magnetic force of eq. 11.18, `F = c l_a x (r_o x l_o) f(|r_o|)`, with the shadow current
/// `l_o = -l_a` (eq. 11.20), i.e. `F = -c f (I - l_a l_a^T) r_o`. `r_o` is the obstacle's position
/// relative to the robot point and `l_a` the (unit) backbone tangent there.
///
/// When `r_o` is along `l_a` that force vanishes (Lemma 2); the chapter's special case then takes
/// for `l_o` a 90-degree rotation of `l_a`, which gives `F = -c f |l_a . r_o| n` with `n` the unit
/// normal of `l_a` toward the side `r_o` leans to (toward `prefer`, projected normal to `l_a`, when
/// exactly collinear). Switching between the two at a threshold makes |F| jump by about 1/tol, so
/// below `collinear_tol` (the sine of the angle between `r_o` and `l_a`) the magnitudes are blended
/// smoothly: with `s = sin`, `w = smoothstep(s / tol)`,
/// `F = -c f |r_o| (w s + (1 - w) |cos|) n`. At `s = tol` this equals the plain expression
/// (`|r_o| s n = (I - l_a l_a^T) r_o`) with the same derivative in `s`; at `s = 0` it is the
/// 90-degree case. Either way `F` is normal to `l_a` (Lemma 3) and `F . r_o <= 0` (Lemma 2).
pub fn magnetic(r_o: &Vector3<f64>, l_a: &Vector3<f64>, c: f64, rb: f64, collinear_tol: f64, prefer: &Vector3<f64>) -> Vector3<f64> {
    let r = r_o.norm();
    let f = magnetic_influence(r, rb);
    if f == 0.0 || r == 0.0 {
        return Vector3::zeros();
    }
    let along = l_a.dot(r_o);
    let lean = r_o - l_a * along;
    let sin_angle = lean.norm() / r;
    if sin_angle >= collinear_tol {
        return l_a.cross(&r_o.cross(&(-l_a))) * (c * f);
    }
    // Re-project: when r_o is nearly along l_a, `lean` carries rounding along l_a of order eps/sin.
    let lean = lean - l_a * l_a.dot(&lean);
    // Below 1e-9 the lean's direction is rounding (its relative error is eps / sin): take the
    // preferred perpendicular instead, on the side r_o leans to, so that F . r_o <= 0 (Lemma 2).
    let n = if lean.norm() > 1e-9 * r { lean.normalize() } else { perpendicular(l_a, prefer) };
    let n = if n.dot(r_o) < 0.0 { -n } else { n };
    let x = sin_angle / collinear_tol;
    let w = x * x * (3.0 - 2.0 * x);
    let cos_angle = along.abs() / r;
    -n * (c * f * r * (w * sin_angle + (1.0 - w) * cos_angle))
}

/// A unit vector normal to `l`, as close as possible to `prefer`.
pub fn perpendicular(l: &Vector3<f64>, prefer: &Vector3<f64>) -> Vector3<f64> {
    let project = |v: &Vector3<f64>| v - l * l.dot(v);
    let mut p = project(prefer);
    if p.norm() < 1e-9 {
        let axis = if l.x.abs() < 0.9 { Vector3::x() } else { Vector3::y() };
        p = project(&axis);
    }
    // Once more: when `prefer` is nearly along l, the first projection keeps an l-component of
    // relative size eps / |p|; the second brings it down to eps.
    project(&p.normalize()).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magnetic_matches_projection_form() {
        let l = Vector3::new(0.2, -0.3, 0.9).normalize();
        let r = Vector3::new(0.01, 0.02, 0.005);
        let f = magnetic(&r, &l, 2.0, 0.05, 0.0, &Vector3::x());
        let expect = -(r - l * l.dot(&r)) * (2.0 * magnetic_influence(r.norm(), 0.05));
        assert!((f - expect).norm() < 1e-12 * expect.norm());
    }

    #[test]
    fn fields_vanish_beyond_influence() {
        assert_eq!(electric_magnitude(0.05, 1.0, 0.04), 0.0);
        assert_eq!(magnetic_influence(0.05, 0.04), 0.0);
        assert!(electric_magnitude(0.01, 1.0, 0.04) > electric_magnitude(0.02, 1.0, 0.04));
    }
}
