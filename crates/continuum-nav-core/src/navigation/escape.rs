//! Local-minimum escape of the guarded navigator: when the tip stops making progress far from its
//! goal (the safety filter holds the body against an obstacle that the tip task pushes it into),
//! plan in tendon space and follow the plan, still through the safety filter.
//!
//! The plan: goal states by inverse kinematics (the first from the current state, the rest from
//! random starts), kept where they clear every sensed obstacle by the planning clearance, then an
//! anytime RRT-Connect ([`super::rrt`]) from the current state to any of them, with the same
//! clearance and the tendon limits as its validity check. Both run a bounded amount of work per
//! tick ([`IK_PER_TICK`] solves, [`CHECKS_PER_TICK`] state checks) while the reactive command
//! goes on, so a plan never stalls the loop. The path is followed waypoint by waypoint at a
//! fraction of the rate limits; the last waypoint (a goal state) hands back to the reactive field
//! (or the tip comes within half the error it was planned at, [`HAND_BACK`] at most). Deterministic: the samplers are seeded xorshift generators.

use std::collections::VecDeque;

use nalgebra::Vector3;

use super::rrt::{distance, Planner, Progress, Space, XorShift};
use super::safety::hidden_surface;
use crate::control::damped_pinv_apply;
use crate::kinematics::Robot;
use crate::obstacles::{closest_contacts, Obstacles};

/// Ticks without progress before an escape is planned (1 s at dt = 0.01 s).
pub const STALL_TICKS: usize = 100;
/// Tip error decrease that counts as progress over the stall window \[m\]: at least this, and
/// at least [`PROGRESS_FRACTION`] of the best tip error so far (the attraction alone, gain 3/s,
/// removes 95 % of it in a window; a tip creeping along an obstacle does not).
pub const PROGRESS: f64 = 2e-3;
pub const PROGRESS_FRACTION: f64 = 0.2;
/// Goal states sought per plan (inverse kinematics from the current state and random starts).
pub const SAMPLES: usize = 24;
/// Inverse-kinematics solves per tick while goal states are sought.
pub const IK_PER_TICK: usize = 2;
/// State checks (one clearance evaluation each) per tick while the trees grow, at most: an edge
/// cut short goes on from where it stopped next tick ([`Planner::advance`]), so among the same
/// sensed obstacles the plan does not depend on this, only the ticks it takes. The robot moves on
/// the reactive command while the plan grows, so the delay is not free: on the chapter families
/// (seed 0, 200 cases each) 8 checks a tick lost 6 goals that the earlier planner (128, a cut
/// connect dropped) held; this planner holds 4 of the 6 at 64 and at 128, 2 at 32, none at 8.
/// 64 costs about half of 128 per planning tick (the criterion bench `escape`).
pub const CHECKS_PER_TICK: usize = 64;
/// State checks per plan before the search gives up (at [`CHECKS_PER_TICK`], 625 ticks: 6.25 s).
pub const MAX_CHECKS: usize = 40_000;
/// Extension length of the trees and edge-check spacing, as fractions of the diagonal of the
/// tendon box (the feasibility oracle's motion-checking resolution).
const STEP_FRACTION: f64 = 0.2;
const RESOLUTION_FRACTION: f64 = 0.005;
/// Planned states keep this much more than the barrier margin \[m\], so that the path followed
/// through the safety filter is not held at the barrier.
pub const PATH_SLACK: f64 = 5e-4;
/// Planned states stay this far inside the tendon limits \[m\] (twice the command's band).
const LIMIT_INSET: f64 = 2.0 * super::LIMIT_BAND;
/// Fraction of each tendon's rate limit at which a path is followed.
const TRACK_FRACTION: f64 = 0.5;
/// Gain of the approach to the last waypoint \[1/s\].
const TRACK_GAIN: f64 = 3.0;
/// A waypoint before the last counts as passed this close \[m\] (tendon space).
const PASS: f64 = 5e-4;
/// The last waypoint counts as reached this close \[m\].
const ARRIVE: f64 = 2e-4;
/// Progress toward the current waypoint that restarts the stall window \[m\].
const WAYPOINT_PROGRESS: f64 = 5e-4;
/// No escape is planned closer than this to the goal \[m\]: there a stall is the field's final
/// approach or a goal beside an obstacle, and a tendon-space path can swing the tip farther
/// than it gains.
pub const NEAR_GOAL: f64 = 0.01;
/// A path is handed back to the reactive field once the tip is within half the tip error it was
/// planned at, and at most this far \[m\] (the field converges from there; the straight
/// tendon-space line to the path's last state can swing the tip away from a goal it is near).
pub const HAND_BACK: f64 = 0.01;
/// A goal that moves farther than this in one tick is a new goal \[m\] (a goal moving along a
/// trajectory is not): the progress monitor restarts.
pub const GOAL_JUMP: f64 = 0.01;

/// A planning pass in progress.
#[derive(Debug, Clone)]
enum Search {
    /// Seeking goal states: the valid ones so far and the number of solves tried.
    Goals { found: Vec<Vec<f64>>, tried: usize },
    /// Growing the trees from `from`, the state the search started at.
    Trees { planner: Box<Planner>, from: Vec<f64> },
}

/// The waypoint to follow this tick.
#[derive(Debug, Clone, Copy)]
pub struct Target<'a> {
    pub state: &'a [f64],
    /// The plan's last waypoint (a goal state): approached with a gain, not passed.
    pub last: bool,
}

/// Escape state carried from tick to tick.
#[derive(Debug, Clone)]
pub struct Escape {
    rng: XorShift,
    best_error: f64,
    since_best: usize,
    search: Option<Search>,
    path: VecDeque<Vec<f64>>,
    best_waypoint: f64,
    /// Tip error below which the path under way is handed back \[m\].
    hand_back: f64,
    /// Plans started so far (for logs and tests).
    pub plans: usize,
    /// Plans that found a path.
    pub found: usize,
}

impl Default for Escape {
    fn default() -> Self {
        Escape {
            rng: XorShift::new(0x9E37_79B9_7F4A_7C15),
            best_error: f64::INFINITY,
            since_best: 0,
            search: None,
            path: VecDeque::new(),
            best_waypoint: f64::INFINITY,
            hand_back: 0.0,
            plans: 0,
            found: 0,
        }
    }
}

/// Valid planning states: inside the tendon limits less [`LIMIT_INSET`], body clear of every
/// sensed obstacle by `clear` \[m\] (a point cloud's unseen surface between samples counted, as
/// the rows count it). A stalled body rests at the barrier, inside that clearance, and its
/// tendons may rest at their limits: within [`START_REACH`] extensions of the start, states as
/// clear as the start itself (less [`START_SLACK`]) and inside the box widened to the start are
/// valid too, so the search can leave it.
struct Validity<'a> {
    robot: &'a Robot,
    obstacles: &'a Obstacles,
    sigmas: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    clear: f64,
    /// Near the start: the start, its reach \[m\], the clearance valid within it \[m\] and the
    /// tendon box widened to hold the start (a stalled command may rest inside the inset).
    start: Option<Near>,
}

#[derive(Debug, Clone)]
struct Near {
    start: Vec<f64>,
    reach: f64,
    floor: f64,
    lo: Vec<f64>,
    hi: Vec<f64>,
}

/// Extensions from the start within which the start's own clearance is enough.
const START_REACH: f64 = 2.0;
/// How much less clear than the start a state near it may be \[m\] (the estimate's jitter).
const START_SLACK: f64 = 2e-4;

impl<'a> Validity<'a> {
    fn new(robot: &'a Robot, obstacles: &'a Obstacles, clear: f64) -> Self {
        let limits = robot.segments().iter().flat_map(|s| [(s.tendon_min + LIMIT_INSET, s.tendon_max - LIMIT_INSET); 3]);
        let (lo, hi): (Vec<f64>, Vec<f64>) = limits.map(|(lo, hi)| (lo.min(0.0), hi.max(0.0))).unzip();
        Validity { robot, obstacles, sigmas: robot.backbone_sigmas(10), lo, hi, clear, start: None }
    }

    /// Holds the `frozen` tendons (3N flags, or empty) at their values in `q`: the planner samples,
    /// solves and checks with them fixed, as the navigator commands them.
    fn holding(mut self, q: &[f64], frozen: &[bool]) -> Self {
        for (k, _) in frozen.iter().enumerate().filter(|(_, f)| **f) {
            self.lo[k] = q[k];
            self.hi[k] = q[k];
        }
        self
    }

    /// Lets states within `reach` \[m\] of `start` be as close as the start less [`START_SLACK`].
    fn leaving(mut self, start: &[f64], reach: f64) -> Self {
        let floor = self.slack(start).min(self.clear) - START_SLACK;
        let lo = self.lo.iter().zip(start).map(|(lo, s)| lo.min(*s)).collect();
        let hi = self.hi.iter().zip(start).map(|(hi, s)| hi.max(*s)).collect();
        self.start = Some(Near { start: start.to_vec(), reach, floor, lo, hi });
        self
    }

    /// The smallest clearance of the body at `x` less each obstacle's unseen surface \[m\].
    fn slack(&self, x: &[f64]) -> f64 {
        let frames = self.robot.frames(x, false);
        closest_contacts(self.robot, &frames, self.obstacles, &self.sigmas, false)
            .iter()
            .enumerate()
            .map(|(g, c)| c.clearance - hidden_surface(self.obstacles, g, c))
            .fold(f64::INFINITY, f64::min)
    }

    fn check(&self, x: &[f64]) -> bool {
        let inside = |lo: &[f64], hi: &[f64]| x.iter().zip(lo.iter().zip(hi)).all(|(v, (lo, hi))| lo <= v && v <= hi);
        match self.start.as_ref().filter(|n| distance(&n.start, x) <= n.reach) {
            Some(n) => inside(&n.lo, &n.hi) && self.slack(x) >= n.floor,
            None => inside(&self.lo, &self.hi) && self.slack(x) >= self.clear,
        }
    }
}

impl Escape {
    /// Forgets the progress history and any plan (e.g. when the goal changes).
    pub fn reset(&mut self) {
        self.best_error = f64::INFINITY;
        self.since_best = 0;
        self.search = None;
        self.path.clear();
        self.best_waypoint = f64::INFINITY;
    }

    /// Whether a plan is being sought.
    pub fn searching(&self) -> bool {
        self.search.is_some()
    }

    /// The phase of the plan being sought: "goal states" ([`IK_PER_TICK`] solves a tick),
    /// "trees" (at most [`CHECKS_PER_TICK`] state checks a tick), or `None` (not planning).
    pub fn phase(&self) -> Option<&'static str> {
        match self.search {
            Some(Search::Goals { .. }) => Some("goal states"),
            Some(Search::Trees { .. }) => Some("trees"),
            None => None,
        }
    }

    /// The waypoint to follow this tick, if an escape path is under way. `tip_error` \[m\] is this
    /// tick's tip error; planned states keep `clear` \[m\] from every sensed obstacle.
    /// `frozen` (3N flags or empty): tendons held fixed (stuck), planned at their current values.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        robot: &Robot,
        q: &[f64],
        goal: &Vector3<f64>,
        tip_error: f64,
        obstacles: &Obstacles,
        clear: f64,
        frozen: &[bool],
    ) -> Option<Target<'_>> {
        if tip_error < self.hand_back {
            // The field converges from here.
            self.path.clear();
        }
        // Passed waypoints; progress is along the path while one is followed, else the tip error.
        while let Some(front) = self.path.front() {
            let d = distance(front, q);
            let tolerance = if self.path.len() == 1 { ARRIVE } else { PASS };
            if d >= tolerance {
                if d < self.best_waypoint - WAYPOINT_PROGRESS {
                    self.best_waypoint = d;
                    self.since_best = 0;
                }
                break;
            }
            self.path.pop_front();
            self.best_waypoint = f64::INFINITY;
            self.since_best = 0;
        }
        if tip_error < self.best_error - PROGRESS.max(PROGRESS_FRACTION * self.best_error) {
            self.best_error = tip_error;
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
        if self.search.is_some() {
            self.advance_search(robot, q, goal, obstacles, clear, frozen);
        } else if self.since_best >= STALL_TICKS && tip_error > NEAR_GOAL {
            self.since_best = 0;
            self.best_error = tip_error;
            self.plans += 1;
            self.hand_back = HAND_BACK.min(0.5 * tip_error);
            self.path.clear();
            self.search = Some(Search::Goals { found: Vec::new(), tried: 0 });
            self.advance_search(robot, q, goal, obstacles, clear, frozen);
        }
        let last = self.path.len() == 1;
        self.path.front().map(|state| Target { state, last })
    }

    /// One tick's work on the plan under way.
    fn advance_search(&mut self, robot: &Robot, q: &[f64], goal: &Vector3<f64>, obstacles: &Obstacles, clear: f64, frozen: &[bool]) {
        let validity = Validity::new(robot, obstacles, clear).holding(q, frozen);
        let search = self.search.take();
        self.search = match search {
            Some(Search::Goals { mut found, tried }) => {
                let limits: Vec<(f64, f64)> = validity.lo.iter().copied().zip(validity.hi.iter().copied()).collect();
                let upto = (tried + IK_PER_TICK).min(SAMPLES);
                for k in tried..upto {
                    let start: Vec<f64> = if k == 0 { q.to_vec() } else { self.random_state(&limits) };
                    if let Some(sol) = solve_ik(robot, &start, goal, &limits) {
                        if validity.check(&sol) {
                            found.push(sol);
                        }
                    }
                }
                if upto < SAMPLES {
                    Some(Search::Goals { found, tried: upto })
                } else if found.is_empty() {
                    None
                } else {
                    let diagonal = distance(&validity.lo, &validity.hi);
                    let seed = (self.rng.uniform() * u64::MAX as f64) as u64;
                    let space =
                        Space { lo: validity.lo.clone(), hi: validity.hi.clone(), step: STEP_FRACTION * diagonal, resolution: RESOLUTION_FRACTION * diagonal };
                    let planner = Planner::new(q, &found, space, seed, MAX_CHECKS);
                    Some(Search::Trees { planner: Box::new(planner), from: q.to_vec() })
                }
            }
            Some(Search::Trees { mut planner, from }) => {
                let reach = START_REACH * STEP_FRACTION * distance(&validity.lo, &validity.hi);
                let near_start = Validity::new(robot, obstacles, clear).holding(&from, frozen).leaving(&from, reach);
                let progress = planner.advance(CHECKS_PER_TICK, &mut |x: &[f64]| near_start.check(x));
                self.after_search(progress, planner, from)
            }
            None => None,
        };
    }

    /// The search to carry on with, or none when `progress` ended it (a found path is followed).
    fn after_search(&mut self, progress: Progress, planner: Box<Planner>, from: Vec<f64>) -> Option<Search> {
        match progress {
            Progress::Searching => Some(Search::Trees { planner, from }),
            Progress::Found(path) => {
                self.found += 1;
                // The first state is where the search started; the robot has moved on since.
                self.path = path.into_iter().skip(1).collect();
                self.best_waypoint = f64::INFINITY;
                self.since_best = 0;
                None
            }
            Progress::Failed => None,
        }
    }

    fn random_state(&mut self, limits: &[(f64, f64)]) -> Vec<f64> {
        limits.iter().map(|(lo, hi)| lo + (hi - lo) * (0.2 + 0.6 * self.rng.uniform())).collect()
    }
}

/// Tendon rates toward the waypoint `target` (3N, into `out`): along the straight tendon-space
/// line at [`TRACK_FRACTION`] of the rate limits, slowing with gain [`TRACK_GAIN`] onto the last.
pub fn track(robot: &Robot, q: &[f64], target: Target<'_>, out: &mut [f64]) {
    for ((o, t), x) in out.iter_mut().zip(target.state).zip(q) {
        *o = t - x;
    }
    let mut scale = f64::INFINITY;
    for (i, seg) in robot.segments().iter().enumerate() {
        for v in &out[3 * i..3 * i + 3] {
            if v.abs() > 0.0 {
                scale = scale.min(TRACK_FRACTION * seg.rate_max / v.abs());
            }
        }
    }
    if target.last || !scale.is_finite() {
        scale = scale.min(TRACK_GAIN);
    }
    out.iter_mut().for_each(|v| *v *= scale);
}

/// Damped Gauss-Newton on the tip position from `start`, kept inside the tendon limits; `None`
/// unless it ends within 1 mm of the goal.
fn solve_ik(robot: &Robot, start: &[f64], goal: &Vector3<f64>, limits: &[(f64, f64)]) -> Option<Vec<f64>> {
    let n3 = robot.n_tendons();
    let n = robot.n_segments() as f64;
    let mut x = start.to_vec();
    let mut jac = vec![0.0; 3 * n3];
    let mut step = vec![0.0; n3];
    for _ in 0..40 {
        let frames = robot.frames(&x, true);
        let tip = robot.pose_jacobian_at(&frames, n, &mut jac).p;
        let e = goal - tip;
        if e.norm() < 2e-4 {
            break;
        }
        damped_pinv_apply(&jac, n3, &e, 0.01, &mut step);
        for ((v, d), (lo, hi)) in x.iter_mut().zip(&step).zip(limits) {
            *v = (*v + d).clamp(*lo, *hi);
        }
    }
    let tip = robot.pose(&x, n).ok()?.p;
    ((tip - goal).norm() < 1e-3).then_some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inverse_kinematics_reaches_a_reachable_goal_within_limits() {
        let r = Robot::default_robot();
        let q_goal = [-0.004, 0.002, 0.002, 0.003, -0.001, -0.002, 0.0, 0.001, -0.001];
        let g = r.pose(&q_goal, 3.0).unwrap().p;
        let limits: Vec<(f64, f64)> = r.segments().iter().flat_map(|s| [(s.tendon_min, s.tendon_max); 3]).collect();
        let sol = solve_ik(&r, &[0.0; 9], &g, &limits).expect("solved");
        assert!((r.pose(&sol, 3.0).unwrap().p - g).norm() < 1e-3);
        assert!(sol.iter().zip(&limits).all(|(v, (lo, hi))| v >= lo && v <= hi));
    }

    #[test]
    fn a_stalled_tip_behind_a_sphere_gets_a_path_whose_every_state_is_clear() {
        let r = Robot::default_robot();
        let q = vec![0.0; 9];
        let q_goal = [-0.006, 0.003, 0.003, -0.006, 0.003, 0.003, 0.0, 0.0, 0.0];
        let g = r.pose(&q_goal, 3.0).unwrap().p;
        let obs = Obstacles { spheres: vec![crate::obstacles::Sphere::new(Vector3::new(0.05, 0.0, 0.2), 0.02)], points: Default::default() };
        let clear = 0.004;
        let mut esc = Escape::default();
        let tip_error = (r.pose(&q, 3.0).unwrap().p - g).norm();
        // Stalled: no progress for the stall window, then the plan's ticks.
        let mut path = None;
        for tick in 0..STALL_TICKS + 2000 {
            if let Some(t) = esc.update(&r, &q, &g, tip_error, &obs, clear, &[]) {
                path = Some((t.state.to_vec(), tick));
                break;
            }
        }
        let (first, tick) = path.expect("a path within the budget");
        assert_eq!(esc.plans, 1);
        assert!(tick > STALL_TICKS, "planned before the stall window ended (tick {tick})");
        let v = Validity::new(&r, &obs, clear);
        let mut states = vec![q.clone(), first];
        states.extend(esc.path.iter().skip(1).cloned());
        assert!((r.pose(states.last().unwrap(), 3.0).unwrap().p - g).norm() < 1e-3, "the path ends at a goal state");
        for w in states.windows(2) {
            for i in 0..=50 {
                let s = i as f64 / 50.0;
                let x: Vec<f64> = w[0].iter().zip(&w[1]).map(|(a, b)| a + s * (b - a)).collect();
                let f = r.frames(&x, false);
                let c = closest_contacts(&r, &f, &obs, &r.backbone_sigmas(10), false)[0].clearance;
                // Checked every 0.5 % of the tendon box's diagonal: between checks a state may
                // come a little closer than the planning clearance.
                assert!(c >= clear - 1e-3, "clearance {c} at s = {s}");
                assert!(v.lo.iter().zip(&x).all(|(lo, x)| x >= lo) && v.hi.iter().zip(&x).all(|(hi, x)| x <= hi));
            }
        }
    }

    #[test]
    fn tracking_moves_straight_toward_the_waypoint_within_the_rates() {
        let r = Robot::default_robot();
        let q = [0.0; 9];
        let t = [0.004, -0.002, -0.002, 0.0, 0.001, -0.001, 0.0, 0.0, 0.0];
        let mut out = [0.0; 9];
        track(&r, &q, Target { state: &t, last: false }, &mut out);
        let rate = r.segments()[0].rate_max;
        let largest = out.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!((largest - TRACK_FRACTION * rate).abs() < 1e-12, "{largest}");
        for (o, t) in out.iter().zip(&t) {
            assert!((o / largest - t / 0.004).abs() < 1e-12);
        }
        // The last waypoint, close by: the gain, not the speed, sets the rates.
        let near = [1e-4, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        track(&r, &q, Target { state: &near, last: true }, &mut out);
        assert!((out[0] - TRACK_GAIN * 1e-4).abs() < 1e-15);
    }
}
