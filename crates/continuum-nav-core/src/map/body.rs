//! The robot's body as the map takes it (balls on the backbone) and where a cell lies against it
//! (inside the body, within `range` of it, or beyond), which the map asks of every stored cell
//! near the body each frame. Two savings, neither changing an answer:
//!
//! - balls are grouped in runs along the backbone, each bounded by one ball, so that a point tests
//!   only the balls of the runs that may come within reach ([`BodyRuns`]);
//! - each cell keeps a lower bound of its distance to the body from the last frame that computed
//!   it (two bytes in the cell's padding), and the map keeps how far the body has moved since
//!   ([`BodyTrack`]): no ball moved by more than that, so the distance shrank by at most that
//!   much, and a cell whose bound still decides is not tested again ([`BodyTrack::reach`]).

use nalgebra::Vector3;

/// Body samples for masking and range: backbone points \[m\] and body radii \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyBall {
    pub center: Vector3<f64>,
    pub radius: f64,
}

/// Balls per run: about 3 cm of backbone at the simulator's sampling, few runs near any one cell.
const RUN: usize = 6;

/// Margin on every bound \[m\]: covers the rounding of the bounds against the distances they
/// bound (a few ulps of decimetres), so every answer is the one of the scan over every ball.
const SLACK: f64 = 1e-9;

/// How far beyond the cut a computed distance is kept exactly \[m\]: a cell farther than that is
/// stored as "at least this far", which stays decisive while the body moves by up to this much.
const HORIZON: f64 = 0.016;

/// Quantum of the stored distance bound \[m\] (15 bits: up to 1.6 m, more than range + horizon).
const QUANTUM: f64 = 5e-5;
/// Flag of a stored bound that is only a lower bound (the distance was beyond the horizon).
const CLIPPED: u16 = 0x8000;

/// Centre and radius of a ball holding every body ball.
pub(super) fn bounding_ball(body: &[BodyBall]) -> (Vector3<f64>, f64) {
    if body.is_empty() {
        return (Vector3::zeros(), f64::INFINITY);
    }
    let c = body.iter().map(|b| b.center).sum::<Vector3<f64>>() / body.len() as f64;
    let r = body.iter().map(|b| (b.center - c).norm() + b.radius).fold(0.0, f64::max);
    (c, r)
}

/// Where a point lies against the body (the least `(p - center).norm() - radius` over the
/// balls, `gap`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Reach {
    /// `gap < 0`.
    Inside,
    /// `0 <= gap <= cut`.
    Within,
    /// `gap > cut`.
    Beyond,
}

/// Squared `r`, or infinity (test always) where `r` is negative: a bound is never tightened by
/// squaring a negative.
fn bound2(r: f64) -> f64 {
    if r >= 0.0 {
        r * r
    } else {
        f64::INFINITY
    }
}

/// The body's balls in runs, each with its bounding ball (laid out by coordinate, so that the
/// test of every run against a point is one branch-free pass), and each run's balls by coordinate
/// too (padded to [`RUN`] with balls at infinity, which never come nearest).
#[derive(Debug, Default)]
pub(super) struct BodyRuns {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    /// Squared distance from the run's centre within which a ball of it may lie within `reach`.
    reach2: Vec<f64>,
    balls: Vec<RunBalls>,
    reach: f64,
}

/// One run's balls: centres by coordinate and radii.
#[derive(Debug, Clone, Copy)]
struct RunBalls {
    x: [f64; RUN],
    y: [f64; RUN],
    z: [f64; RUN],
    r: [f64; RUN],
    /// The radius of every ball of the run, when they are all the same (a segment's body is one
    /// tube): the least clearance is then that of the least squared distance.
    same_r: Option<f64>,
}

impl BodyRuns {
    /// The runs of `body` for distances up to `reach` \[m\].
    pub(super) fn new(body: &[BodyBall], reach: f64) -> Self {
        let mut runs = BodyRuns { reach, ..Default::default() };
        for chunk in body.chunks(RUN) {
            let (c, r) = bounding_ball(chunk);
            runs.x.push(c.x);
            runs.y.push(c.y);
            runs.z.push(c.z);
            runs.r.push(r);
            // Every ball of the run is at least |p - c| - r outside.
            runs.reach2.push(bound2(r + reach + SLACK));
            let same_r = chunk.iter().all(|b| b.radius == chunk[0].radius).then_some(chunk[0].radius);
            let mut balls = RunBalls { x: [f64::INFINITY; RUN], y: [0.0; RUN], z: [0.0; RUN], r: [0.0; RUN], same_r };
            for (i, b) in chunk.iter().enumerate() {
                (balls.x[i], balls.y[i], balls.z[i], balls.r[i]) = (b.center.x, b.center.y, b.center.z, b.radius);
            }
            runs.balls.push(balls);
        }
        runs
    }

    /// The least `(p - center).norm() - radius` over the balls these runs were built of when it
    /// is at most the runs' reach (that value exactly, as the scan over every ball computes it);
    /// otherwise some value above the reach, at most the least distance.
    pub(super) fn gap(&self, p: &Vector3<f64>) -> f64 {
        // Balls farther than this are left out.
        let mut best = self.reach + SLACK;
        let n = self.x.len();
        // A run's squared distance is recomputed where it is needed rather than kept in an array
        // per pass: zeroing such an array cost more than the few products (this is asked of every
        // new cell near the body, thousands per frame). The same expression gives the same value.
        let d2 = |run: usize| {
            let (dx, dy, dz) = (p.x - self.x[run], p.y - self.y[run], p.z - self.z[run]);
            dx * dx + dy * dy + dz * dz
        };
        let mut base = 0;
        while base < n {
            let end = (base + 64).min(n);
            let mut near = 0u64;
            // The nearest run first (the lowest index among equals): its balls bound the others',
            // which are then mostly skipped whole.
            let (mut first, mut first_d2) = (0, f64::INFINITY);
            for run in base..end {
                let e = d2(run);
                let i = run - base;
                if e <= self.reach2[run] {
                    near |= 1u64 << i;
                    if e < first_d2 {
                        (first, first_d2) = (i, e);
                    }
                }
            }
            if near != 0 {
                near &= !(1u64 << first);
                let mut next = Some((first, first_d2));
                while let Some((i, e)) = next {
                    let run = base + i;
                    if e <= bound2(best + self.r[run] + SLACK) {
                        best = best.min(self.balls[run].gap(p));
                    }
                    next = (near != 0).then(|| {
                        let i = near.trailing_zeros() as usize;
                        (i, d2(base + i))
                    });
                    near &= near.wrapping_sub(1);
                }
            }
            base = end;
        }
        best
    }
}

impl RunBalls {
    /// The least `(p - center).norm() - radius` over the run's balls, every ball computed (no
    /// branch per ball; a ball the scan would have skipped is farther than the best so far, so
    /// the least is the same). `x*x + y*y + z*z` and its square root: nalgebra's norm, the scan's
    /// value. With one radius, one square root: the rounded square root and the subtraction of
    /// the same radius are both monotonic, so the least of the results is the result of the
    /// least squared distance, bit for bit.
    #[inline]
    fn gap(&self, p: &Vector3<f64>) -> f64 {
        let mut e2 = [0.0; RUN];
        for i in 0..RUN {
            let (dx, dy, dz) = (p.x - self.x[i], p.y - self.y[i], p.z - self.z[i]);
            e2[i] = dx * dx + dy * dy + dz * dz;
        }
        match self.same_r {
            Some(r) => e2.iter().fold(f64::INFINITY, |a, &b| a.min(b)).sqrt() - r,
            None => e2.iter().zip(&self.r).fold(f64::INFINITY, |a, (&e, &r)| a.min(e.sqrt() - r)),
        }
    }
}

/// How far the body has moved, frame by frame, for the cells' stored distance bounds: a bound
/// stored at epoch `e` (1..=255; 0: none) is loosened by the motion since.
#[derive(Debug, Clone)]
pub(super) struct BodyTrack {
    last: Vec<BodyBall>,
    voxel: f64,
    /// Motion summed over the frames \[m\]: each frame, the most any ball moved (centre plus
    /// radius change).
    moved: f64,
    /// `moved` at each epoch (minus infinity where a bound of that epoch is no bound).
    at: [f64; 256],
    epoch: u8,
}

impl Default for BodyTrack {
    fn default() -> Self {
        BodyTrack { last: Vec::new(), voxel: f64::NAN, moved: 0.0, at: [f64::NEG_INFINITY; 256], epoch: 0 }
    }
}

impl BodyTrack {
    /// A new frame with `body` on a map of voxel `voxel`: the next epoch. A body of another
    /// number of balls, or another voxel, voids every stored bound.
    pub(super) fn advance(&mut self, body: &[BodyBall], voxel: f64) {
        let step = if body.len() == self.last.len() && voxel == self.voxel {
            self.last.iter().zip(body).map(|(a, b)| (a.center - b.center).norm() + (a.radius - b.radius).abs()).fold(0.0, f64::max)
        } else {
            f64::NAN
        };
        self.epoch = if self.epoch == 255 { 1 } else { self.epoch + 1 };
        if step.is_finite() {
            self.moved += step;
        } else {
            self.at.fill(f64::NEG_INFINITY);
            self.moved = 0.0;
        }
        self.at[usize::from(self.epoch)] = self.moved;
        self.last.clear();
        self.last.extend_from_slice(body);
        self.voxel = voxel;
    }

    /// Where `p` (a cell's centre, its bound `gap` stored at epoch `gap_at`) lies against the body
    /// with `cut` \[m\] (`runs` built of the body with reach `cut + HORIZON`): from the bound when
    /// it decides, else from the balls, storing the new bound.
    #[inline]
    pub(super) fn reach(&self, runs: &BodyRuns, p: &Vector3<f64>, cut: f64, gap: &mut u16, gap_at: &mut u8) -> Reach {
        // The epoch reused next frame is voided now (its entry is about to be overwritten).
        let next = if self.epoch == 255 { 1 } else { self.epoch + 1 };
        if *gap_at != 0 && *gap_at != next {
            let since = self.moved - self.at[usize::from(*gap_at)] + SLACK;
            let q = f64::from(*gap & !CLIPPED) * QUANTUM;
            let lo = q - QUANTUM - since;
            let hi = if *gap & CLIPPED != 0 { f64::INFINITY } else { q + 2.0 * QUANTUM + since };
            if lo > cut {
                return Reach::Beyond;
            }
            if lo > 0.0 && hi <= cut {
                return Reach::Within;
            }
        }
        self.measure(runs, p, cut, gap, gap_at)
    }

    /// [`BodyTrack::reach`] from the balls, storing the new bound. Kept out of line: the stored
    /// bound decides for most cells, and that test is inlined into the map's pass over its cells.
    #[inline(never)]
    fn measure(&self, runs: &BodyRuns, p: &Vector3<f64>, cut: f64, gap: &mut u16, gap_at: &mut u8) -> Reach {
        let g = runs.gap(p);
        if g < 0.0 {
            // No bound kept: an epoch left behind would read as a fresh one once reused.
            *gap_at = 0;
            return Reach::Inside;
        }
        let clipped = if g >= cut + HORIZON { CLIPPED } else { 0 };
        // g >= 0 here: the cast truncates as floor does (no libm call).
        *gap = ((g / QUANTUM).min(f64::from(!CLIPPED)) as u16) | clipped;
        *gap_at = self.epoch;
        if g <= cut {
            Reach::Within
        } else {
            Reach::Beyond
        }
    }

    /// The reach [`BodyRuns`] are built with for `cut`.
    pub(super) fn runs_reach(cut: f64) -> f64 {
        cut + HORIZON
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan(body: &[BodyBall], p: &Vector3<f64>) -> f64 {
        body.iter().map(|b| (p - b.center).norm() - b.radius).fold(f64::INFINITY, f64::min)
    }

    fn backbone(bend: f64, shift: f64) -> Vec<BodyBall> {
        (0..61)
            .map(|i| {
                let s = i as f64 / 60.0;
                BodyBall { center: Vector3::new(bend * (3.0 * s).sin() + shift, 0.02 * s * s, 0.3 * s), radius: 0.012 - 0.004 * s }
            })
            .collect()
    }

    fn grid() -> impl Iterator<Item = Vector3<f64>> {
        (0..40 * 40 * 40).map(|n| {
            let (i, j, k) = (n % 40, (n / 40) % 40, n / 1600);
            Vector3::new(-0.1 + 0.005 * i as f64, -0.1 + 0.005 * j as f64, -0.05 + 0.01 * k as f64)
        })
    }

    #[test]
    fn the_runs_give_what_the_scan_over_every_ball_gives() {
        let reach = 0.056;
        // A tapered body (runs of several radii) and one tube of segments of their own radii
        // (a run straddles two): both ways of taking a run's least.
        let tapered = backbone(0.05, 0.0);
        let stepped: Vec<BodyBall> = tapered.iter().enumerate().map(|(i, b)| BodyBall { radius: 0.012 - 0.002 * (i / 20) as f64, ..*b }).collect();
        for body in [tapered, stepped] {
            let runs = BodyRuns::new(&body, reach);
            let (mut near, mut far) = (0, 0);
            for p in grid() {
                let (g, s) = (runs.gap(&p), scan(&body, &p));
                if s <= reach {
                    assert_eq!(g, s, "{p:?}");
                    near += 1;
                } else {
                    assert!(g > reach && g <= s + SLACK, "{p:?}: {g} against {s}");
                    far += 1;
                }
            }
            assert!(near > 1000 && far > 1000, "{near} {far}");
        }
        assert_eq!(BodyRuns::new(&[], reach).gap(&Vector3::zeros()), reach + SLACK);
        // More runs than one pass of 64 takes.
        let long: Vec<BodyBall> = (0..500).map(|i| BodyBall { center: Vector3::new(0.0, 0.0, 0.002 * i as f64), radius: 0.01 }).collect();
        let runs = BodyRuns::new(&long, reach);
        for p in grid().step_by(5) {
            let (g, s) = (runs.gap(&p), scan(&long, &p));
            assert!(if s <= reach { g == s } else { g > reach && g <= s + SLACK }, "{p:?}: {g} against {s}");
        }
    }

    /// What a scan at clearance `s` \[m\] says of a point for the cut `cut` \[m\].
    fn expected(s: f64, cut: f64) -> Reach {
        if s < 0.0 {
            Reach::Inside
        } else if s <= cut {
            Reach::Within
        } else {
            Reach::Beyond
        }
    }

    #[test]
    fn stored_bounds_answer_as_the_scan_while_the_body_moves() {
        // The body bends and slides frame by frame (faster in some frames than the horizon), is
        // replaced by a shorter one once and the bounds wrap through every epoch: every answer is
        // the scan's, and most come from the stored bounds.
        let cut = 0.04;
        let pts: Vec<Vector3<f64>> = grid().step_by(7).collect();
        let mut bounds = vec![(0u16, 0u8); pts.len()];
        let mut track = BodyTrack::default();
        let (mut asked, mut computed) = (0usize, 0usize);
        for f in 0..600 {
            let step = if f % 97 == 50 { 0.03 } else { 0.0004 };
            let mut body = backbone(0.05 * (0.01 * f as f64).cos(), step * (f % 3) as f64);
            if f == 300 {
                body.truncate(40);
            }
            track.advance(&body, 0.002);
            let runs = BodyRuns::new(&body, BodyTrack::runs_reach(cut));
            for (p, (g, at)) in pts.iter().zip(bounds.iter_mut()) {
                let s = scan(&body, p);
                let want = expected(s, cut);
                let before = *at;
                let got = track.reach(&runs, p, cut, g, at);
                assert_eq!(got, want, "frame {f}, {p:?}: scan {s}");
                asked += 1;
                if *at != before || got == Reach::Inside {
                    computed += 1;
                }
            }
        }
        assert!(computed < asked / 3, "{computed} of {asked} computed");
    }

    #[test]
    fn bounds_older_than_the_epochs_are_voided() {
        // The body slides, stands still for longer than 255 frames (the bounds keep deciding and
        // the epochs wrap), then slides on: the motion before the stillness still counts.
        let cut = 0.04;
        let pts: Vec<Vector3<f64>> = grid().step_by(3).collect();
        let mut bounds = vec![(0u16, 0u8); pts.len()];
        let mut track = BodyTrack::default();
        for f in 0..340usize {
            let x = 0.001 * f.min(20) as f64 + 0.001 * f.saturating_sub(300) as f64;
            let body = backbone(0.0, x);
            track.advance(&body, 0.002);
            let runs = BodyRuns::new(&body, BodyTrack::runs_reach(cut));
            for (p, (g, at)) in pts.iter().zip(bounds.iter_mut()) {
                let s = scan(&body, p);
                let want = expected(s, cut);
                assert_eq!(track.reach(&runs, p, cut, g, at), want, "frame {f}, {p:?}: scan {s}");
            }
        }
    }
}
