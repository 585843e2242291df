//! `[[goals]]`: the goal sequence of a scenario, a fixed point or a circle each.

use serde::{Deserialize, Serialize};

/// A circular goal trajectory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CircleSpec {
    pub center: [f64; 3],
    pub radius: f64,
    /// Seconds per revolution (negative: clockwise about `normal`).
    pub period: f64,
    #[serde(default = "CircleSpec::default_normal")]
    pub normal: [f64; 3],
    /// Angle at the start of this goal \[rad\].
    #[serde(default)]
    pub phase: f64,
}

impl CircleSpec {
    fn default_normal() -> [f64; 3] {
        [0.0, 0.0, 1.0]
    }
}

/// Where a goal is.
#[derive(Debug, Clone, PartialEq)]
pub enum GoalTarget {
    /// A fixed point \[m\].
    Position([f64; 3]),
    /// A point moving on a circle.
    Circle(CircleSpec),
}

/// One goal of the sequence. The sequence moves on when `duration` has passed since this goal
/// began, or `hold` seconds after the tip first came within `goal_tolerance` of it; the last goal
/// stays.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GoalFile", into = "GoalFile")]
pub struct GoalSpec {
    pub target: GoalTarget,
    pub duration: Option<f64>,
    pub hold: Option<f64>,
}

impl GoalSpec {
    /// A fixed goal with no time limit and no hold.
    pub fn at(position: [f64; 3]) -> Self {
        GoalSpec { target: GoalTarget::Position(position), duration: None, hold: None }
    }

    pub fn is_position(&self) -> bool {
        matches!(self.target, GoalTarget::Position(_))
    }
}

/// The file form of a goal: exactly one of `position` and `circle`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GoalFile {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    position: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "super::tables::table_opt")]
    circle: Option<CircleSpec>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    duration: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    hold: Option<f64>,
}

impl TryFrom<GoalFile> for GoalSpec {
    type Error = String;
    fn try_from(f: GoalFile) -> Result<Self, String> {
        let target = match (f.position, f.circle) {
            (Some(p), None) => GoalTarget::Position(p),
            (None, Some(c)) => GoalTarget::Circle(c),
            (Some(_), Some(_)) => return Err("expected exactly one of 'position' and 'circle', got both".into()),
            (None, None) => return Err("expected exactly one of 'position' and 'circle', got neither".into()),
        };
        Ok(GoalSpec { target, duration: f.duration, hold: f.hold })
    }
}

impl From<GoalSpec> for GoalFile {
    fn from(g: GoalSpec) -> Self {
        let (position, circle) = match g.target {
            GoalTarget::Position(p) => (Some(p), None),
            GoalTarget::Circle(c) => (None, Some(c)),
        };
        GoalFile { position, circle, duration: g.duration, hold: g.hold }
    }
}
