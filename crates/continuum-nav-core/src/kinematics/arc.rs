//! One constant-curvature arc: its shape functions, exact and smooth through the straight
//! configuration, its transform and the transform's derivatives.

use nalgebra::{Matrix3, Vector3};

use super::Pose;

/// Below this `u = theta^2` the shape functions are summed as series (no cancellation).
const SERIES_BELOW: f64 = 0.25;

/// Terms of the series.
const TERMS: usize = 9;

/// The series coefficients `(c1_n, c2_n)` = `((-1)^n/(2n+2)!, (-1)^n/(2n+1)!)`, computed at
/// compile time by the recurrence the series used to run per call (the same divisions, so the
/// same bits): a position costs no division.
const COEFFS: [(f64, f64); TERMS] = {
    let mut out = [(0.0, 0.0); TERMS];
    let (mut c1, mut c2) = (0.5, 1.0);
    let mut n = 0;
    while n < TERMS {
        out[n] = (c1, c2);
        let nf = n as f64;
        c1 /= -((2.0 * nf + 3.0) * (2.0 * nf + 4.0));
        c2 /= -((2.0 * nf + 2.0) * (2.0 * nf + 3.0));
        n += 1;
    }
    out
};

/// Shape functions of `u = theta^2` and their u-derivatives:
/// `f1 = (1 - cos theta)/theta^2`, `f2 = sin theta / theta`.
#[derive(Debug, Clone, Copy)]
struct Shape {
    f1: f64,
    f2: f64,
    df1: f64,
    df2: f64,
}

/// `(f1, f2)` of [`shape`] alone, by the same operations (positions need no derivatives).
pub(super) fn shape_values(u: f64) -> (f64, f64) {
    if u < SERIES_BELOW {
        let (mut f1, mut f2) = (0.0, 0.0);
        let mut un = 1.0;
        for &(c1, c2) in &COEFFS {
            f1 += c1 * un;
            f2 += c2 * un;
            un *= u;
        }
        (f1, f2)
    } else {
        let t = u.sqrt();
        let (s, c) = t.sin_cos();
        ((1.0 - c) / u, s / t)
    }
}

fn shape(u: f64) -> Shape {
    if u < SERIES_BELOW {
        // f1 = sum (-u)^n/(2n+2)!, f2 = sum (-u)^n/(2n+1)!; 9 terms reach ~1e-19 at u = 0.25.
        let (mut f1, mut f2, mut df1, mut df2) = (0.0, 0.0, 0.0, 0.0);
        let mut un = 1.0; // u^n
        let mut un1 = 0.0; // n u^(n-1)
        for (n, &(c1, c2)) in COEFFS.iter().enumerate() {
            f1 += c1 * un;
            f2 += c2 * un;
            df1 += c1 * un1;
            df2 += c2 * un1;
            un1 = (n as f64 + 1.0) * un;
            un *= u;
        }
        Shape { f1, f2, df1, df2 }
    } else {
        let t = u.sqrt();
        let (s, c) = t.sin_cos();
        Shape { f1: (1.0 - c) / u, f2: s / t, df1: (t * s - 2.0 * (1.0 - c)) / (2.0 * u * u), df2: (t * c - s) / (2.0 * u * t) }
    }
}

/// Local transform of an arc with bend vector (bx, by) and length s, with its derivatives with
/// respect to (bx, by, s): `dp` has one column per parameter, `dr[k]` is `dR/dparam_k`
/// (`dR/ds = 0`).
#[derive(Debug, Clone, Copy)]
pub struct ArcPose {
    pub pose: Pose,
    pub dp: Matrix3<f64>,
    pub dr: [Matrix3<f64>; 2],
}

/// Transform of a constant-curvature arc, `R = Rz(phi) Ry(theta) Rz(-phi)` (Rodrigues about the
/// axis `(-sin phi, cos phi, 0)`), `p = s * (f1 bx, f1 by, f2)`.
pub fn arc_pose(bx: f64, by: f64, s: f64, with_derivatives: bool) -> ArcPose {
    let u = bx * bx + by * by;
    let sh = shape(u);
    let p = Vector3::new(s * sh.f1 * bx, s * sh.f1 * by, s * sh.f2);
    // W = [omega]_x with omega = (-by, bx, 0); W^2 = omega omega^T - u I.
    let w = Matrix3::new(0.0, 0.0, bx, 0.0, 0.0, by, -bx, -by, 0.0);
    let w2 = Matrix3::new(-bx * bx, -bx * by, 0.0, -bx * by, -by * by, 0.0, 0.0, 0.0, -u);
    let r = Matrix3::identity() + w * sh.f2 + w2 * sh.f1;
    let pose = Pose { r, p };
    if !with_derivatives {
        return ArcPose { pose, dp: Matrix3::zeros(), dr: [Matrix3::zeros(); 2] };
    }
    let dp = Matrix3::new(
        s * (sh.f1 + 2.0 * bx * bx * sh.df1),
        s * 2.0 * bx * by * sh.df1,
        sh.f1 * bx,
        s * 2.0 * bx * by * sh.df1,
        s * (sh.f1 + 2.0 * by * by * sh.df1),
        sh.f1 * by,
        s * 2.0 * bx * sh.df2,
        s * 2.0 * by * sh.df2,
        sh.f2,
    );
    let dw_x = Matrix3::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0);
    let dw_y = Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -1.0, 0.0);
    let dw2_x = Matrix3::new(-2.0 * bx, -by, 0.0, -by, 0.0, 0.0, 0.0, 0.0, -2.0 * bx);
    let dw2_y = Matrix3::new(0.0, -bx, 0.0, -bx, -2.0 * by, 0.0, 0.0, 0.0, -2.0 * by);
    let drx = w * (2.0 * bx * sh.df2) + dw_x * sh.f2 + w2 * (2.0 * bx * sh.df1) + dw2_x * sh.f1;
    let dry = w * (2.0 * by * sh.df2) + dw_y * sh.f2 + w2 * (2.0 * by * sh.df1) + dw2_y * sh.f1;
    ArcPose { pose, dp, dr: [drx, dry] }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_functions_agree_across_series_switch() {
        for &u in &[SERIES_BELOW * (1.0 - 1e-12), SERIES_BELOW] {
            let a = shape(u);
            let t = u.sqrt();
            assert!((a.f1 - (1.0 - t.cos()) / u).abs() < 1e-15);
            assert!((a.f2 - t.sin() / t).abs() < 1e-15);
        }
        let lo = shape(SERIES_BELOW - 1e-13);
        let hi = shape(SERIES_BELOW + 1e-13);
        assert!((lo.df1 - hi.df1).abs() < 1e-12 && (lo.df2 - hi.df2).abs() < 1e-12);
    }

    #[test]
    fn values_equal_the_full_shape_bit_for_bit() {
        for &u in &[0.0, 1e-9, 0.1, SERIES_BELOW - 1e-13, SERIES_BELOW, 0.7, 2.5] {
            let full = shape(u);
            assert_eq!(shape_values(u), (full.f1, full.f2));
        }
    }
}
