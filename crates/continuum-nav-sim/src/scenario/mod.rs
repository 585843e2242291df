//! Scenario files: the robot, timing, sensors, estimator, navigator, plant, goals and obstacles of
//! one simulated experiment, composed from the algorithms' own configs. Parsed from TOML, JSON or
//! plain data with `deny_unknown_fields` (a misspelt key is an error naming it and the keys that
//! were expected, every error names its key path), then validated value by value.

pub(crate) mod checks;
mod goals;
mod obstacles;
pub(crate) mod tables;

use serde::{Deserialize, Serialize};

use continuum_nav_core::kinematics::MAX_SEGMENTS;
use continuum_nav_core::{Error, EstimatorConfig, NavigatorConfig, Result, Robot, Segment, TrackerConfig};

pub use goals::{CircleSpec, GoalSpec, GoalTarget};
pub use obstacles::{Motion, ObstacleSpec, PathMode, SinusoidSpec};

use crate::faults::FaultSpec;
use crate::plant::PlantSpec;
use crate::sensor::SensorSpec;
use crate::shapes::{BoxSpec, CapsuleSpec, PlaneSpec};
use checks::{check_nonneg, check_period, check_pos, check_vec, scenario_err, within};

fn default_dt() -> f64 {
    0.01
}
fn default_length() -> f64 {
    0.1
}
fn default_offset() -> f64 {
    0.01
}
fn default_radius() -> f64 {
    0.012
}
fn default_segments() -> usize {
    3
}

/// `[robot]`: N uniform segments, optionally overridden per segment by `[[robot.segment]]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    #[serde(default = "default_segments")]
    pub segments: usize,
    #[serde(default = "default_length")]
    pub length: f64,
    #[serde(default = "default_offset")]
    pub tendon_offset: f64,
    #[serde(default = "default_radius")]
    pub radius: f64,
    /// Tendon deviation limits \[m\]; default +-15 % of length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_max: Option<f64>,
    /// Tendon rate limit \[m/s\]; default 20 % of length per second.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_max: Option<f64>,
    /// Per-segment parameters, base first (their number overrides `segments`); a key a
    /// segment leaves out takes the `[robot]` table's value.
    #[serde(default, skip_serializing_if = "Vec::is_empty", rename = "segment", deserialize_with = "tables::tables")]
    pub segment: Vec<SegmentSpec>,
}

/// `[[robot.segment]]`: the keys of `[robot]`, each optional.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SegmentSpec {
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub length: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_offset: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tendon_max: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rate_max: Option<f64>,
}

impl Default for RobotSpec {
    fn default() -> Self {
        RobotSpec { segments: 3, length: 0.1, tendon_offset: 0.01, radius: 0.012, tendon_min: None, tendon_max: None, rate_max: None, segment: Vec::new() }
    }
}

impl RobotSpec {
    /// One segment from the uniform keys, each overridden by `over` where it sets one. Limits a
    /// table leaves out default to +-15 % (deviations) and 20 % per second (rates) of the
    /// segment's own length.
    fn segment_from(&self, over: &SegmentSpec) -> Segment {
        let mut seg = Segment::new(over.length.unwrap_or(self.length), over.tendon_offset.unwrap_or(self.tendon_offset), over.radius.unwrap_or(self.radius));
        if let Some(v) = over.tendon_min.or(self.tendon_min) {
            seg.tendon_min = v;
        }
        if let Some(v) = over.tendon_max.or(self.tendon_max) {
            seg.tendon_max = v;
        }
        if let Some(v) = over.rate_max.or(self.rate_max) {
            seg.rate_max = v;
        }
        seg
    }

    pub fn build(&self) -> Result<Robot> {
        if !self.segment.is_empty() {
            if self.segment.len() > MAX_SEGMENTS {
                return Err(scenario_err("robot.segment", &format!("at most {MAX_SEGMENTS} segments"), self.segment.len()));
            }
            return Robot::new(self.segment.iter().map(|s| self.segment_from(s)).collect()).map_err(|e| self.rekey(e));
        }
        if self.segments == 0 {
            return Err(Error::Scenario("robot.segments: expected a positive number of segments, got 0".into()));
        }
        if self.segments > MAX_SEGMENTS {
            return Err(scenario_err("robot.segments", &format!("at most {MAX_SEGMENTS} segments"), self.segments));
        }
        Robot::new(vec![self.segment_from(&SegmentSpec::default()); self.segments]).map_err(|e| self.rekey(e))
    }

    /// The robot's own errors name `segments[i].key`; in the file the value comes from
    /// `[[robot.segment]]` number i when that table sets the key, else from `[robot]`.
    fn rekey(&self, e: Error) -> Error {
        let m = match within("robot")(e) {
            Error::Scenario(m) => m,
            other => return other,
        };
        let Some(rest) = m.strip_prefix("robot.segments[") else {
            return Error::Scenario(m);
        };
        let Some((index, tail)) = rest.split_once("].") else {
            return Error::Scenario(m);
        };
        let key = tail.split(':').next().unwrap_or("");
        let over = index.parse::<usize>().ok().and_then(|i| self.segment.get(i));
        let set = |s: &SegmentSpec, k: &str| match k {
            "length" => s.length.is_some(),
            "tendon_offset" => s.tendon_offset.is_some(),
            "radius" => s.radius.is_some(),
            "tendon_min" => s.tendon_min.is_some(),
            "tendon_max" => s.tendon_max.is_some(),
            "rate_max" => s.rate_max.is_some(),
            "tendon_min/tendon_max" => s.tendon_min.is_some() || s.tendon_max.is_some(),
            _ => true,
        };
        match over {
            Some(s) if set(s, key) => Error::Scenario(format!("robot.segment[{index}].{tail}")),
            _ => Error::Scenario(format!("robot.{tail}")),
        }
    }
}

/// `[initial]`: where the true robot and the estimate start.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InitialSpec {
    /// True tendon state at t = 0 (3N values); default straight (zeros).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub q: Vec<f64>,
    /// Initial estimate of segment 1 (and of the others before they join); default straight.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub q_estimate: Vec<f64>,
}

fn default_duration() -> f64 {
    10.0
}
fn default_tolerance() -> f64 {
    5e-3
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    #[serde(default)]
    pub name: String,
    #[serde(default)]
    pub description: String,
    /// Tick length \[s\].
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulated time \[s\].
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Seed of the sensor noise (overridden by `simulate(seed=...)`).
    #[serde(default)]
    pub seed: u64,
    /// Tip distance below which a goal counts as reached \[m\].
    #[serde(default = "default_tolerance")]
    pub goal_tolerance: f64,
    /// Stop the run once the last goal is reached and held for `hold` (or at once).
    #[serde(default)]
    pub stop_at_goal: bool,
    #[serde(default, deserialize_with = "tables::table")]
    pub robot: RobotSpec,
    #[serde(default, deserialize_with = "tables::table")]
    pub initial: InitialSpec,
    #[serde(default, deserialize_with = "tables::table")]
    pub sensor: SensorSpec,
    #[serde(default, deserialize_with = "tables::table")]
    pub estimator: EstimatorConfig,
    #[serde(default, deserialize_with = "tables::table")]
    pub navigator: NavigatorConfig,
    #[serde(default, deserialize_with = "tables::table")]
    pub plant: PlantSpec,
    /// Obstacle memory of the navigator's sphere tracker.
    #[serde(default, deserialize_with = "tables::table")]
    pub tracker: TrackerConfig,
    /// Injected sensor and actuator faults (none by default).
    #[serde(default, deserialize_with = "tables::table")]
    pub faults: FaultSpec,
    #[serde(deserialize_with = "tables::tables")]
    pub goals: Vec<GoalSpec>,
    #[serde(default, deserialize_with = "tables::tables")]
    pub obstacles: Vec<ObstacleSpec>,
    /// Static boxes (seen only by `[sensor.camera]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "tables::tables")]
    pub boxes: Vec<BoxSpec>,
    /// Static planes, walls (seen only by `[sensor.camera]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "tables::tables")]
    pub planes: Vec<PlaneSpec>,
    /// Static capsules, e.g. pipes or rods (seen only by `[sensor.camera]`).
    #[serde(default, skip_serializing_if = "Vec::is_empty", deserialize_with = "tables::tables")]
    pub capsules: Vec<CapsuleSpec>,
}

/// Joins a deserializer's key path and message: `goals\[1\].circle.radius: invalid type ...`.
fn keyed(path: &serde_path_to_error::Path, message: &str) -> Error {
    let message = checks::plain_words(&message.replace('`', "'"));
    let path = path.to_string();
    if path.is_empty() || path == "." {
        // A missing top-level key: name it (`goals: missing field 'goals'`).
        match message.strip_prefix("missing field '").and_then(|m| m.split('\'').next()) {
            Some(key) => Error::Scenario(format!("{key}: {message}")),
            None => Error::Scenario(message),
        }
    } else if let Some(rest) = message.strip_prefix('.') {
        Error::Scenario(format!("{path}.{rest}"))
    } else {
        Error::Scenario(format!("{path}: {message}"))
    }
}

impl Scenario {
    /// Parses TOML text and validates it.
    pub fn from_toml(text: &str) -> Result<Scenario> {
        let de = toml::Deserializer::parse(text).map_err(|e| {
            let message = checks::plain_words(&e.message().replace('`', "'").replace('\n', "; "));
            let key = e.span().and_then(|r| key_at(text, r.start));
            Error::Scenario(key.map_or(String::new(), |k| k + ": ") + message.trim_end_matches("; ") + &span_hint(text, e.span()))
        })?;
        let s: Scenario = serde_path_to_error::deserialize(de).map_err(|e| match keyed(e.path(), e.inner().message()) {
            Error::Scenario(m) => Error::Scenario(m + &span_hint(text, e.inner().span())),
            other => other,
        })?;
        s.validate()?;
        Ok(s)
    }

    /// Parses JSON text (the plain-data form that crosses process boundaries) and validates it.
    pub fn from_json(text: &str) -> Result<Scenario> {
        let mut de = serde_json::Deserializer::from_str(text);
        let s: Scenario = serde_path_to_error::deserialize(&mut de).map_err(|e| keyed(e.path(), &e.inner().to_string()))?;
        s.validate()?;
        Ok(s)
    }

    /// Parses TOML or JSON text: JSON when the first non-blank character is `{`.
    pub fn from_text(text: &str) -> Result<Scenario> {
        if text.trim_start().starts_with('{') {
            Scenario::from_json(text)
        } else {
            Scenario::from_toml(text)
        }
    }

    /// Deserializes from any serde data source (e.g. Python values) with key paths in errors,
    /// then validates.
    pub fn deserialize_from<'de, D: serde::Deserializer<'de>>(de: D) -> Result<Scenario>
    where
        D::Error: std::fmt::Display,
    {
        let s = Scenario::deserialize_unvalidated(de)?;
        s.validate()?;
        Ok(s)
    }

    /// [`Scenario::deserialize_from`] without the validation, for a caller that checks what the
    /// deserializer made of its input first (the Python bridge: bools read as numbers) and then
    /// calls [`Scenario::validate`].
    pub fn deserialize_unvalidated<'de, D: serde::Deserializer<'de>>(de: D) -> Result<Scenario>
    where
        D::Error: std::fmt::Display,
    {
        serde_path_to_error::deserialize(de).map_err(|e| keyed(e.path(), &e.inner().to_string()))
    }

    pub fn to_toml(&self) -> Result<String> {
        toml::to_string(self).map_err(|e| Error::Scenario(e.to_string()))
    }

    pub fn to_json(&self) -> Result<String> {
        serde_json::to_string(self).map_err(|e| Error::Scenario(e.to_string()))
    }

    /// Number of ticks of a full run (t = 0 included).
    pub fn n_ticks(&self) -> usize {
        (self.duration / self.dt).round() as usize + 1
    }

    /// Checks every value; the error names the key path and what was expected. Each table is
    /// checked by the type that owns it (the navigator's, the estimator's, the sensor's ...).
    pub fn validate(&self) -> Result<()> {
        check_pos("dt", self.dt)?;
        check_pos("duration", self.duration)?;
        // Every tick is recorded (~0.5 kB for 3 segments): keep a run within memory.
        if self.duration / self.dt > 1e6 {
            return Err(scenario_err("duration", "at most 1e6 ticks of dt (split longer runs)", self.duration / self.dt));
        }
        check_pos("goal_tolerance", self.goal_tolerance)?;
        let robot = self.robot.build()?;
        // A run records every tick: refuse one whose record would not fit, before it starts.
        crate::recorder::check_record_size(robot.n_segments(), self.obstacles.len(), self.n_ticks(), self.duration)?;
        let n3 = robot.n_tendons();
        for (key, q) in [("initial.q", &self.initial.q), ("initial.q_estimate", &self.initial.q_estimate)] {
            if !q.is_empty() {
                if q.len() != n3 {
                    return Err(scenario_err(key, &format!("{n3} tendon deviations (3 per segment)"), q.len()));
                }
                check_vec(key, q)?;
                robot.check_q(key, q).map_err(|e| Error::Scenario(e.to_string()))?;
                for (i, seg) in robot.segments().iter().enumerate() {
                    for j in 0..3 {
                        let v = q[3 * i + j];
                        if v < seg.tendon_min || v > seg.tendon_max {
                            return Err(scenario_err(
                                &format!("{key}[{}]", 3 * i + j),
                                &format!("a value within the tendon limits [{}, {}]", seg.tendon_min, seg.tendon_max),
                                v,
                            ));
                        }
                    }
                }
            }
        }
        self.sensor.validate()?;
        self.estimator.validate().map_err(within("estimator"))?;
        if self.estimator.measurement_noise.is_none() && self.sensor.noise <= 0.0 {
            return Err(scenario_err("estimator.measurement_noise", "a positive variance when sensor.noise is 0", "none"));
        }
        self.navigator.validate().map_err(within("navigator"))?;
        // What the run builds from these tables must build (a scenario that validates runs).
        crate::build_estimator(self, &robot).map_err(within("estimator"))?;
        self.plant.validate()?;
        self.tracker.validate().map_err(within("tracker"))?;
        self.faults.validate(robot.n_segments())?;
        if self.goals.is_empty() {
            return Err(scenario_err("goals", "at least one [[goals]] entry", 0));
        }
        for (i, g) in self.goals.iter().enumerate() {
            let key = format!("goals[{i}]");
            match &g.target {
                GoalTarget::Position(p) => check_vec(&format!("{key}.position"), p)?,
                GoalTarget::Circle(c) => {
                    check_vec(&format!("{key}.circle.center"), &c.center)?;
                    check_pos(&format!("{key}.circle.radius"), c.radius)?;
                    check_period(&format!("{key}.circle.period"), c.period.abs())
                        .map_err(|_| scenario_err(&format!("{key}.circle.period"), "a number of seconds with 1e-6 <= |period| <= 1e6", c.period))?;
                    check_vec(&format!("{key}.circle.normal"), &c.normal)?;
                    let nn = c.normal.iter().map(|v| v * v).sum::<f64>();
                    if nn < 1e-24 {
                        return Err(scenario_err(&format!("{key}.circle.normal"), "a non-zero vector", "zero"));
                    }
                    if !c.phase.is_finite() {
                        return Err(scenario_err(&format!("{key}.circle.phase"), "a finite angle", c.phase));
                    }
                }
            }
            if let Some(d) = g.duration {
                check_pos(&format!("{key}.duration"), d)?;
            }
            if let Some(h) = g.hold {
                check_nonneg(&format!("{key}.hold"), h)?;
            }
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let key = format!("obstacles[{i}]");
            check_vec(&format!("{key}.center"), &o.center)?;
            check_pos(&format!("{key}.radius"), o.radius)?;
            match &o.motion {
                Motion::Static => {}
                Motion::Waypoints { points, speed, .. } => {
                    for (k, w) in points.iter().enumerate() {
                        check_vec(&format!("{key}.waypoints[{k}]"), w)?;
                    }
                    check_pos(&format!("{key}.speed"), *speed)?;
                }
                Motion::Sinusoid(sn) => {
                    check_vec(&format!("{key}.sinusoid.amplitude"), &sn.amplitude)?;
                    check_period(&format!("{key}.sinusoid.period"), sn.period)?;
                    if !sn.phase.is_finite() {
                        return Err(scenario_err(&format!("{key}.sinusoid.phase"), "a finite angle", sn.phase));
                    }
                }
            }
            check_nonneg(&format!("{key}.start"), o.start)?;
        }
        for (i, b) in self.boxes.iter().enumerate() {
            b.validate(&format!("boxes[{i}]"))?;
        }
        for (i, c) in self.capsules.iter().enumerate() {
            c.validate(&format!("capsules[{i}]"))?;
        }
        for (i, p) in self.planes.iter().enumerate() {
            p.validate(&format!("planes[{i}]"))?;
        }
        Ok(())
    }

    /// Checks `[[obstacles]]` tables outside a scenario (the world's `spheres_at`) exactly as a
    /// scenario's validation does; the error names `obstacles[i].key`.
    pub fn validate_obstacles(obstacles: &[ObstacleSpec]) -> Result<()> {
        let mut s = Scenario::from_toml("[[goals]]\nposition = [0.0, 0.0, 0.3]\n")?;
        s.obstacles = obstacles.to_vec();
        s.validate()
    }

    /// Measurement variance used by the estimator.
    pub fn measurement_variance(&self) -> f64 {
        self.estimator.measurement_noise.unwrap_or(self.sensor.noise * self.sensor.noise)
    }
}

/// The key path of the TOML line holding byte `offset`, for syntax errors (which the parser
/// reports by position only): the table header in effect (`[[goals]]` counted, so
/// `goals[1]`) and the key before the line's `=`.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[start..].lines().next().unwrap_or("");
    let bare = |k: &str| !k.is_empty() && k.chars().all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.');
    let mut table = String::new();
    let mut counts: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for l in text[..start].lines() {
        let l = l.split('#').next().unwrap_or("").trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.strip_suffix("]]")) {
            let n = counts.entry(name.trim().to_string()).or_insert(0);
            table = format!("{}[{}]", name.trim(), *n);
            *n += 1;
        } else if let Some(name) = l.strip_prefix('[').and_then(|r| r.strip_suffix(']')) {
            // `[goals.circle]` belongs to the last `[[goals]]`.
            let name = name.trim();
            table = match name.split_once('.') {
                Some((head, rest)) if counts.contains_key(head) => format!("{head}[{}].{rest}", counts[head] - 1),
                _ => name.to_string(),
            };
        }
    }
    let key = line.split('=').next().map(str::trim).filter(|k| line.contains('=') && bare(k));
    match (table.is_empty(), key) {
        (_, None) if table.is_empty() => None,
        (true, Some(k)) => Some(k.to_string()),
        (false, Some(k)) => Some(format!("{table}.{k}")),
        (false, None) => Some(table),
        _ => None,
    }
}

fn span_hint(text: &str, span: Option<std::ops::Range<usize>>) -> String {
    match span {
        Some(r) if r.start <= text.len() => {
            let line = text[..r.start].matches('\n').count() + 1;
            format!(" (line {line})")
        }
        _ => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = "[[goals]]\nposition = [0.05, 0.0, 0.25]\n";

    #[test]
    fn minimal_scenario_parses_with_defaults() {
        let s = Scenario::from_toml(MINIMAL).unwrap();
        assert_eq!(s.robot.segments, 3);
        assert_eq!(s.dt, 0.01);
        let back = Scenario::from_toml(&s.to_toml().unwrap()).unwrap();
        assert_eq!(back, s);
        assert_eq!(Scenario::from_json(&s.to_json().unwrap()).unwrap(), s);
    }

    #[test]
    fn unknown_key_is_named() {
        let e = Scenario::from_toml(&format!("dtt = 0.1\n{MINIMAL}")).unwrap_err().to_string();
        assert!(e.contains("dtt"), "{e}");
        let e = Scenario::from_toml(&format!("{MINIMAL}[navigator]\ngian = 1.0\n")).unwrap_err().to_string();
        assert!(e.contains("gian") && e.contains("gain"), "{e}");
    }

    #[test]
    fn bad_value_is_named() {
        let e = Scenario::from_toml(&format!("dt = -0.1\n{MINIMAL}")).unwrap_err().to_string();
        assert!(e.contains("dt: expected a positive"), "{e}");
        let e = Scenario::from_toml("[[goals]]\nposition = [0.0, 0.0, 0.2]\n[[obstacles]]\ncenter = [0.0, 0.0, 0.1]\nradius = 0.0\n").unwrap_err().to_string();
        assert!(e.contains("obstacles[0].radius"), "{e}");
    }
}
