//! The simulated world: where each sphere is at time t, and which goal is active.

use nalgebra::Vector3;

use continuum_nav_core::fields::perpendicular;
use continuum_nav_core::obstacles::Sphere;

use crate::scenario::{GoalSpec, GoalTarget, Motion, ObstacleSpec, PathMode};

impl ObstacleSpec {
    /// Position of the sphere's centre at time t \[s\].
    pub fn center_at(&self, t: f64) -> Vector3<f64> {
        let c = Vector3::from(self.center);
        let tau = (t - self.start).max(0.0);
        match &self.motion {
            Motion::Static => c,
            Motion::Sinusoid(s) => {
                let w = (2.0 * std::f64::consts::PI * tau / s.period + s.phase).sin() - s.phase.sin();
                c + Vector3::from(s.amplitude) * w
            }
            Motion::Waypoints { points, speed, path } => along_waypoints(c, points, *speed * tau, *path),
        }
    }

    /// The sphere at time t.
    pub fn sphere_at(&self, t: f64) -> Sphere {
        Sphere::new(self.center_at(t), self.radius)
    }
}

/// The point at distance `d` along the polyline from `c` through `waypoints`.
fn along_waypoints(c: Vector3<f64>, waypoints: &[[f64; 3]], mut d: f64, path: PathMode) -> Vector3<f64> {
    let mut pts: Vec<Vector3<f64>> = std::iter::once(c).chain(waypoints.iter().map(|w| Vector3::from(*w))).collect();
    if path == PathMode::Loop {
        pts.push(c);
    }
    let seglens: Vec<f64> = pts.windows(2).map(|w| (w[1] - w[0]).norm()).collect();
    let total: f64 = seglens.iter().sum();
    if total <= 0.0 {
        return c;
    }
    match path {
        PathMode::Once => d = d.min(total),
        PathMode::Loop => d %= total,
        PathMode::Pingpong => {
            d %= 2.0 * total;
            if d > total {
                d = 2.0 * total - d;
            }
        }
    }
    for (k, l) in seglens.iter().enumerate() {
        if d <= *l || k == seglens.len() - 1 {
            let f = if *l > 0.0 { (d / l).min(1.0) } else { 0.0 };
            return pts[k] + (pts[k + 1] - pts[k]) * f;
        }
        d -= l;
    }
    *pts.last().unwrap_or(&c)
}

/// The goal sequence: which goal is active, and where it is.
#[derive(Debug, Clone)]
pub struct GoalSequence {
    goals: Vec<GoalSpec>,
    index: usize,
    started: f64,
    reached_at: Option<f64>,
    /// For every goal: the time it was first reached (position goals only).
    pub reached: Vec<Option<f64>>,
}

impl GoalSequence {
    /// A sequence of at least one goal.
    pub fn new(goals: Vec<GoalSpec>) -> continuum_nav_core::Result<Self> {
        if goals.is_empty() {
            return Err(continuum_nav_core::Error::InvalidArgument { name: "goals".into(), expected: "at least one goal".into(), got: "0".into() });
        }
        let n = goals.len();
        Ok(GoalSequence { goals, index: 0, started: 0.0, reached_at: None, reached: vec![None; n] })
    }

    pub fn index(&self) -> usize {
        self.index
    }

    /// Position \[m\] and velocity \[m/s\] of the active goal at time t.
    pub fn target(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let c = match &self.goals[self.index].target {
            GoalTarget::Position(p) => return (Vector3::from(*p), Vector3::zeros()),
            GoalTarget::Circle(c) => c,
        };
        let n = Vector3::from(c.normal).normalize();
        let e1 = perpendicular(&n, &Vector3::x());
        let e2 = n.cross(&e1);
        let w = 2.0 * std::f64::consts::PI / c.period;
        let a = w * (t - self.started) + c.phase;
        let p = Vector3::from(c.center) + (e1 * a.cos() + e2 * a.sin()) * c.radius;
        let v = (-e1 * a.sin() + e2 * a.cos()) * (c.radius * w);
        (p, v)
    }

    /// Records the tip error of this tick and moves on to the next goal when due.
    pub fn advance(&mut self, t: f64, tip_error: f64, tolerance: f64) {
        let g = &self.goals[self.index];
        if g.is_position() && tip_error < tolerance && self.reached_at.is_none() {
            self.reached_at = Some(t);
            self.reached[self.index].get_or_insert(t);
        }
        if self.index + 1 >= self.goals.len() {
            return;
        }
        let by_time = g.duration.is_some_and(|d| t - self.started >= d);
        let by_reach = match (g.hold, self.reached_at) {
            (Some(h), Some(r)) => t - r >= h,
            _ => false,
        };
        if by_time || by_reach {
            self.index += 1;
            self.started = t;
            self.reached_at = None;
        }
    }

    /// Whether the run may stop: on the last goal, reached, and held.
    pub fn finished(&self, t: f64) -> bool {
        let g = &self.goals[self.index];
        self.index + 1 == self.goals.len()
            && match self.reached_at {
                Some(r) => t - r >= g.hold.unwrap_or(0.0),
                None => false,
            }
    }
}
