//! Local-minimum escape of the guarded navigator: when the tip stops making progress far from its
//! goal (the safety filter holds the body against an obstacle that the tip task pushes it into),
//! plan in tendon space. Sample goal configurations by inverse kinematics from random starts,
//! keep those that clear every sensed obstacle themselves and along the straight tendon-space
//! segment from the current state, and track the nearest one (`u = k (q* - q)`), still through the
//! safety filter. Deterministic: the sampler is a seeded xorshift generator.

use nalgebra::Vector3;

use crate::control::{damped_pinv_apply, rate_scale};
use crate::kinematics::Robot;
use crate::obstacles::{closest_contacts, Obstacles};

/// Ticks without progress before an escape is planned (1 s at dt = 0.01 s).
pub const STALL_TICKS: usize = 100;
/// Tip error decrease that counts as progress over the stall window \[m\].
pub const PROGRESS: f64 = 2e-3;
/// IK starts sampled per plan.
pub const SAMPLES: usize = 24;
/// Points checked on each tendon-space segment.
const SEGMENT_CHECKS: usize = 12;
/// Gain of the tendon-space tracking \[1/s\].
const TRACK_GAIN: f64 = 3.0;
/// No escape is planned closer than this to the goal \[m\] (the field converges there).
pub const NEAR_GOAL: f64 = 0.01;

/// Escape state carried from tick to tick.
#[derive(Debug, Clone)]
pub struct Escape {
    rng: u64,
    best_error: f64,
    since_best: usize,
    target: Option<Vec<f64>>,
    /// Later waypoints of the plan (a via state's successor), tracked after `target`.
    then: Option<Vec<f64>>,
    /// Plans made so far (for logs and tests).
    pub plans: usize,
}

impl Default for Escape {
    fn default() -> Self {
        Escape { rng: 0x9E37_79B9_7F4A_7C15, best_error: f64::INFINITY, since_best: 0, target: None, then: None, plans: 0 }
    }
}

impl Escape {
    /// Forgets the progress history (e.g. when the goal changes).
    pub fn reset(&mut self) {
        self.best_error = f64::INFINITY;
        self.since_best = 0;
        self.target = None;
        self.then = None;
    }

    fn uniform(&mut self) -> f64 {
        // xorshift64*
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        (self.rng.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// The tendon-space target to track this tick, if an escape is under way. `tip_error` \[m\] is
    /// this tick's tip error; planned configurations keep `clear` \[m\] from every sensed obstacle.
    pub fn update(&mut self, robot: &Robot, q: &[f64], goal: &Vector3<f64>, tip_error: f64, obstacles: &Obstacles, clear: f64) -> Option<&[f64]> {
        if tip_error < self.best_error - PROGRESS {
            self.best_error = tip_error;
            self.since_best = 0;
        } else {
            self.since_best += 1;
        }
        if let Some(t) = &self.target {
            let dist: f64 = t.iter().zip(q).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
            // Reached the target configuration: on to the next waypoint, or (at the last one, or
            // near the goal) back to the reactive field.
            if tip_error < NEAR_GOAL {
                self.target = None;
                self.then = None;
            } else if dist < 2e-4 {
                self.target = self.then.take();
            }
        }
        if self.since_best >= STALL_TICKS && tip_error > NEAR_GOAL {
            self.since_best = 0;
            self.best_error = tip_error;
            self.plans += 1;
            let (target, then) = self.plan(robot, q, goal, obstacles, clear).unwrap_or_default();
            self.target = target;
            self.then = then;
        }
        self.target.as_deref()
    }

    /// A clear tendon-space path to a goal configuration: straight (`(sol, None)`), or through a
    /// via state (`(via, Some(sol))`) when no straight segment is clear.
    #[allow(clippy::type_complexity)]
    fn plan(&mut self, robot: &Robot, q: &[f64], goal: &Vector3<f64>, obstacles: &Obstacles, clear: f64) -> Option<(Option<Vec<f64>>, Option<Vec<f64>>)> {
        let limits: Vec<(f64, f64)> = robot.segments().iter().flat_map(|s| [(s.tendon_min, s.tendon_max); 3]).collect();
        let sigmas = robot.backbone_sigmas(10);
        let clearance = |x: &[f64]| -> f64 {
            let frames = robot.frames(x, false);
            closest_contacts(robot, &frames, obstacles, &sigmas, false).iter().map(|c| c.clearance).fold(f64::INFINITY, f64::min)
        };
        let segment_free = |a: &[f64], b: &[f64]| {
            (1..=SEGMENT_CHECKS).all(|i| {
                let s = i as f64 / SEGMENT_CHECKS as f64;
                let x: Vec<f64> = a.iter().zip(b).map(|(a, b)| a + s * (b - a)).collect();
                clearance(&x) >= clear
            })
        };
        let dist = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(a, b)| (a - b) * (a - b)).sum::<f64>().sqrt();
        // Goal configurations: the first from the current state (the nearest), the rest random.
        let mut solutions: Vec<Vec<f64>> = Vec::new();
        for k in 0..SAMPLES {
            let start: Vec<f64> = if k == 0 { q.to_vec() } else { self.random_state(&limits) };
            if let Some(sol) = solve_ik(robot, &start, goal, &limits) {
                if clearance(&sol) >= clear {
                    solutions.push(sol);
                }
            }
        }
        solutions.sort_by(|a, b| dist(a, q).total_cmp(&dist(b, q)));
        if let Some(sol) = solutions.iter().find(|s| segment_free(q, s)) {
            return Some((Some(sol.clone()), None));
        }
        // Through a via state: the shortest two-leg path whose legs are both clear.
        let mut best: Option<(f64, Vec<f64>, Vec<f64>)> = None;
        for _ in 0..SAMPLES {
            let via = self.random_state(&limits);
            if clearance(&via) < clear || !segment_free(q, &via) {
                continue;
            }
            for sol in &solutions {
                let length = dist(q, &via) + dist(&via, sol);
                if best.as_ref().is_some_and(|(l, _, _)| *l <= length) {
                    continue;
                }
                if segment_free(&via, sol) {
                    best = Some((length, via.clone(), sol.clone()));
                    break;
                }
            }
        }
        best.map(|(_, via, sol)| (Some(via), Some(sol)))
    }

    fn random_state(&mut self, limits: &[(f64, f64)]) -> Vec<f64> {
        limits.iter().map(|(lo, hi)| lo + (hi - lo) * (0.2 + 0.6 * self.uniform())).collect()
    }
}

/// Tendon rates `k (q* - q)` toward the target, within the rate limits (scaled, direction kept).
pub fn track(robot: &Robot, q: &[f64], target: &[f64], out: &mut [f64]) {
    for ((o, t), x) in out.iter_mut().zip(target).zip(q) {
        *o = TRACK_GAIN * (t - x);
    }
    let scale = rate_scale(robot, out);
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
    fn a_plan_is_clear_of_the_obstacles_all_along_its_segment() {
        let r = Robot::default_robot();
        let q = [0.0; 9];
        let g = r.pose(&[-0.006, 0.003, 0.003, -0.006, 0.003, 0.003, 0.0, 0.0, 0.0], 3.0).unwrap().p;
        let obs = Obstacles { spheres: vec![crate::obstacles::Sphere::new(Vector3::new(0.05, 0.0, 0.2), 0.02)], points: Default::default() };
        let mut esc = Escape::default();
        if let Some((Some(t), None)) = esc.plan(&r, &q, &g, &obs, 0.003) {
            for i in 0..=20 {
                let s = i as f64 / 20.0;
                let x: Vec<f64> = q.iter().zip(&t).map(|(a, b)| a + s * (b - a)).collect();
                let f = r.frames(&x, false);
                let c = closest_contacts(&r, &f, &obs, &r.backbone_sigmas(10), false)[0].clearance;
                assert!(c >= 0.003 - 2e-3, "clearance {c} at s = {s}");
            }
        }
    }
}
