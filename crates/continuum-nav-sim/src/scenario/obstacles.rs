//! `[[obstacles]]`: spheres of the simulated world, static, along waypoints, or on a sinusoid.
//! The navigator never reads these: it sees only what the obstacle sensor reports.

use serde::{Deserialize, Serialize};

/// How a moving sphere goes through its waypoints.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum PathMode {
    /// Stop at the last waypoint.
    #[default]
    Once,
    /// Back to the first waypoint and again.
    Loop,
    /// Back and forth.
    Pingpong,
}

/// Sinusoidal motion about the centre: `center + amplitude * (sin(2 pi t / period + phase) - sin(phase))`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SinusoidSpec {
    pub amplitude: [f64; 3],
    pub period: f64,
    #[serde(default)]
    pub phase: f64,
}

/// How a sphere's centre moves after `start`.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    Static,
    /// Through `points` after the centre at `speed` \[m/s\].
    Waypoints {
        points: Vec<[f64; 3]>,
        speed: f64,
        path: PathMode,
    },
    Sinusoid(SinusoidSpec),
}

/// A sphere of the world.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "ObstacleFile", into = "ObstacleFile")]
pub struct ObstacleSpec {
    pub center: [f64; 3],
    pub radius: f64,
    pub motion: Motion,
    /// Motion starts at this time \[s\].
    pub start: f64,
}

impl ObstacleSpec {
    /// A static sphere.
    pub fn fixed(center: [f64; 3], radius: f64) -> Self {
        ObstacleSpec { center, radius, motion: Motion::Static, start: 0.0 }
    }
}

/// The file form: `waypoints` (with `speed` and `path`) or `sinusoid`, or neither (static).
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ObstacleFile {
    center: [f64; 3],
    radius: f64,
    /// Further points visited after `center`, at `speed`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    waypoints: Vec<[f64; 3]>,
    /// Speed along the waypoints \[m/s\].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    speed: Option<f64>,
    #[serde(default)]
    path: PathMode,
    #[serde(default, skip_serializing_if = "Option::is_none", deserialize_with = "super::tables::table_opt")]
    sinusoid: Option<SinusoidSpec>,
    #[serde(default)]
    start: f64,
}

impl TryFrom<ObstacleFile> for ObstacleSpec {
    type Error = String;
    fn try_from(f: ObstacleFile) -> Result<Self, String> {
        let motion = match (f.waypoints.is_empty(), f.sinusoid) {
            (true, None) => Motion::Static,
            (true, Some(s)) => Motion::Sinusoid(s),
            (false, Some(_)) => return Err("expected either 'waypoints' or 'sinusoid', not both".into()),
            (false, None) => match f.speed {
                Some(speed) => Motion::Waypoints { points: f.waypoints, speed, path: f.path },
                // A leading '.' joins the message to the obstacle's key path.
                None => return Err(".speed: expected a speed [m/s] for the waypoints, got none".into()),
            },
        };
        Ok(ObstacleSpec { center: f.center, radius: f.radius, motion, start: f.start })
    }
}

impl From<ObstacleSpec> for ObstacleFile {
    fn from(o: ObstacleSpec) -> Self {
        let (waypoints, speed, path, sinusoid) = match o.motion {
            Motion::Static => (Vec::new(), None, PathMode::Once, None),
            Motion::Waypoints { points, speed, path } => (points, Some(speed), path, None),
            Motion::Sinusoid(s) => (Vec::new(), None, PathMode::Once, Some(s)),
        };
        ObstacleFile { center: o.center, radius: o.radius, waypoints, speed, path, sinusoid, start: o.start }
    }
}
