//! The slack bound (`navigator.slack_band`): a tendon commanded longer than its path carries no
//! tension, so lengthening it further moves nothing and leaves dead time before it pulls again
//! (the rod's slack tendons). These are the rows that keep each tendon's commanded length within
//! the band of its estimated path length, and the per-coordinate caps the tip task is fitted to.

use super::safety::Barrier;
use super::UNWIND_TIME;

/// The slack rows: per tendon, its commanded length minus its estimated path length after this
/// tick, `c + dt * sum u`, kept within `band` \[m\], or brought back toward it over
/// [`UNWIND_TIME`] when already beyond. Tendon j of segment i runs through segments 0..=i, where
/// the model's length change of each is that segment's deviation j (same offsets; the rod
/// plant's tension law uses the same sum), so `c` is `lag` (3N, commanded minus estimated
/// deviations \[m\]) summed over those segments. `dt` \[s\]. Empty when `band <= 0` or `lag` is
/// not `n3` long (no lag known).
pub fn rows(lag: &[f64], band: f64, dt: f64, n3: usize) -> Vec<Barrier> {
    if band <= 0.0 || lag.len() != n3 {
        return Vec::new();
    }
    let mut rows = Vec::with_capacity(n3);
    for i in 0..n3 / 3 {
        for j in 0..3 {
            let c: f64 = (0..=i).map(|k| lag[3 * k + j]).sum();
            let bound = if c <= band { (band - c) / dt } else { -(c - band) / UNWIND_TIME };
            let mut a = vec![0.0; n3];
            (0..=i).for_each(|k| a[3 * k + j] = 1.0);
            rows.push(Barrier { a, bound, aa: (i + 1) as f64 });
        }
    }
    rows
}

/// Upper caps on the rates (`n3`) \[m/s\] within which every row of `rows` ([`rows`]) holds where
/// its bound is not negative: a row bounds the sum of its i+1 coordinates, so each of them gets
/// an equal share, the least over the rows it enters. Never below 0 (a row already beyond the
/// band asks for an unwinding that the QP's rows give; the task is only kept from adding to it).
/// `None` when there are no rows.
pub fn caps(rows: &[Barrier], n3: usize) -> Option<Vec<f64>> {
    if rows.is_empty() {
        return None;
    }
    let mut caps = vec![f64::INFINITY; n3];
    for row in rows {
        let cap = (row.bound / row.aa).max(0.0);
        for (c, a) in caps.iter_mut().zip(&row.a) {
            if *a != 0.0 {
                *c = c.min(cap);
            }
        }
    }
    Some(caps)
}

/// How far a tendon's commanded length may run short of its estimated path before the fitted
/// tip task no longer asks it to pull \[m\]: the rod plant's tendons saturate at 1 mm (50 N at
/// 5e4 N/m), and pulling on past that only compresses the rod (co-contraction). 4 mm: on
/// paper-fig11-11 on the rod the fit without this floor collided (-15 mm, the rod's tip jumping
/// 20 mm from the estimate's as the pulled segment buckled); 1, 2 and 4 mm all kept it clear,
/// and on the tuning seed 11 (180 rod cases) 4 mm held as many goals as no floor (136) where
/// 1 mm held 129 with a collision.
pub const PULL_LIMIT: f64 = 4e-3;

/// Per coordinate (`n3`): whether a tendon it drives (tendon j of segment i runs through
/// segments 0..=i) is commanded more than `limit` \[m\] shorter than its estimated path (the
/// summed `lag`, as in [`rows`]). Empty `lag`: none.
pub fn pulled(lag: &[f64], limit: f64, n3: usize) -> Vec<bool> {
    let mut out = vec![false; n3];
    if lag.len() != n3 {
        return out;
    }
    for i in 0..n3 / 3 {
        for j in 0..3 {
            let c: f64 = (0..=i).map(|k| lag[3 * k + j]).sum();
            if c < -limit {
                (0..=i).for_each(|k| out[3 * k + j] = true);
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{damped_pinv_apply, jacobian_apply};
    use crate::navigation::attraction::{default_tip_jacobian, fit_task};
    use nalgebra::Vector3;

    fn row_value(row: &Barrier, u: &[f64]) -> f64 {
        row.a.iter().zip(u).map(|(a, v)| a * v).sum()
    }

    /// Rates within the caps, and the caps themselves, keep every row whose bound is not
    /// negative, for lags on either side of the band.
    #[test]
    fn rates_within_the_caps_keep_every_row() {
        let dt = 0.01;
        let band = 3e-4;
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let lag: Vec<f64> = (0..9).map(|_| 2e-3 * (uniform() - 0.5)).collect();
            let rs = rows(&lag, band, dt, 9);
            assert_eq!(rs.len(), 9);
            let c = caps(&rs, 9).unwrap();
            assert!(c.iter().all(|v| *v >= 0.0 && v.is_finite()));
            let u: Vec<f64> = c.iter().map(|cap| cap * uniform() - 0.05 * uniform()).collect();
            for row in rs.iter().filter(|r| r.bound >= 0.0) {
                assert!(row_value(row, &u) <= row.bound + 1e-12, "{} > {}", row_value(row, &u), row.bound);
                assert!(row_value(row, &c) <= row.bound + 1e-12);
            }
        }
    }

    /// The tip task fitted to the caps keeps its tip velocity where the caps clip the plain
    /// task's lengthening of a slack tendon (clipping alone turns the tip), and keeps the caps.
    #[test]
    fn the_task_fitted_to_the_caps_keeps_its_tip_velocity() {
        let q = [0.003, -0.001, 0.002, 0.001, 0.0, -0.002, 0.002, -0.001, 0.0];
        let (_, jac) = default_tip_jacobian(&q);
        let v_goal = Vector3::new(0.004, -0.002, 0.001);
        let mut plain = vec![0.0; 9];
        damped_pinv_apply(&jac, 9, &v_goal, 0.0, &mut plain);
        // The tendon that the plain task lengthens most is already slack.
        let k = (0..9).max_by(|a, b| plain[*a].total_cmp(&plain[*b])).unwrap();
        assert!(plain[k] > 0.0);
        let mut lag = vec![0.0; 9];
        lag[k] = 1e-3;
        let c = caps(&rows(&lag, 3e-4, 0.01, 9), 9).unwrap();
        assert_eq!(c[k], 0.0);
        let bx: Vec<(f64, f64)> = c.iter().map(|cap| (-1.0, cap.min(1.0))).collect();
        let clipped: Vec<f64> = plain.iter().zip(&bx).map(|(v, (lo, hi))| v.clamp(*lo, *hi)).collect();
        assert!((jacobian_apply(&jac, 9, &clipped) - v_goal).norm() > 1e-3 * v_goal.norm());
        let mut fitted = plain.clone();
        fit_task(&jac, 9, 0.0, &v_goal, &bx, &mut fitted);
        assert!(fitted.iter().zip(&bx).all(|(v, (lo, hi))| *lo - 1e-12 <= *v && *v <= *hi + 1e-12), "{fitted:?}");
        assert!((jacobian_apply(&jac, 9, &fitted) - v_goal).norm() < 1e-9);
    }

    /// A tendon pulled past the limit marks every coordinate it runs through (its column in the
    /// segments up to its own), and nothing else.
    #[test]
    fn pulled_marks_the_column_of_an_overpulled_tendon() {
        let mut lag = vec![0.0; 9];
        lag[3 + 2] = -3e-3;
        lag[2] = -2e-3;
        // Tendon 2 of segment 1 runs -5 mm short; of segment 2, -5 mm too; of segment 0, -2 mm.
        let p = pulled(&lag, 4e-3, 9);
        assert_eq!(p, vec![false, false, true, false, false, true, false, false, true]);
        assert!(pulled(&lag, 6e-3, 9).iter().all(|v| !v));
        assert!(pulled(&[], 4e-3, 9).iter().all(|v| !v));
    }

    #[test]
    fn no_rows_without_a_band_or_a_lag() {
        assert!(rows(&[0.0; 9], 0.0, 0.01, 9).is_empty());
        assert!(rows(&[], 3e-4, 0.01, 9).is_empty());
        assert!(caps(&[], 9).is_none());
    }
}
