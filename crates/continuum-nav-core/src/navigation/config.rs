//! The navigator's settings: method, priority and gains, validated on construction so that every
//! entry point (Rust, Python keyword arguments, scenario files, ROS parameters) gets the same
//! one-line error naming the key.

use crate::error::{check_non_negative, check_positive, invalid, Result};

/// Repulsion method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum Method {
    /// The project's navigator (the default): tip task first, magnetic avoidance of every nearby
    /// obstacle in its null space, and the QP safety filter (`navigation::guarded`).
    #[default]
    Guarded,
    /// The chapter's points subjected to potentials, eq. 11.12.
    Electric,
    /// The chapter's artificial current along the backbone with a shadow current on the
    /// obstacle, eq. 11.18.
    Magnetic,
    /// Attraction only (for estimation experiments and baselines).
    None,
}

impl Method {
    /// Every method, in the order the CLI and the benchmark list them.
    pub const ALL: [Method; 4] = [Method::Guarded, Method::Electric, Method::Magnetic, Method::None];

    pub fn parse(s: &str) -> Result<Method> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| invalid("method", "one of \"guarded\", \"electric\", \"magnetic\", \"none\"", format!("{s:?}")))
    }

    pub fn name(&self) -> &'static str {
        match self {
            Method::Guarded => "guarded",
            Method::Electric => "electric",
            Method::Magnetic => "magnetic",
            Method::None => "none",
        }
    }
}

/// How the repulsive tendon rates combine with the attractive ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum Priority {
    /// The chapter's eq. 11.14: `u = J_e^+ v_goal + J_a^+ v_obs`.
    #[default]
    Sum,
    /// Repulsion projected into the null space of the tip task,
    /// `u = J_e^+ v_goal + (I - J_e^+ J_e) J_a^+ v_obs`: the body dodges with its redundancy while
    /// the tip keeps heading for the goal (the safety filter still bounds the approach).
    Nullspace,
}

/// Which additions of this project run on top of the chapter's methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum Profile {
    /// This project's navigator: the repulsive speed is capped at `max_repulsive_speed` and the
    /// safety filter (`barrier_*`) bounds the approach to every obstacle.
    #[default]
    Project,
    /// The methods exactly as the chapter states them: no safety filter and no cap on the
    /// repulsive speed; only the tendon rate and length limits bound the command (eq. 11.14 with
    /// `priority = "sum"`). The attraction keeps `max_tip_speed` and `feedforward`.
    Published,
}

/// The body points the contributing body-point/obstacle pair is taken from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum ContactPoints {
    /// Each method as published: the closest point subjected to potentials for electric, the
    /// closest point of the continuous backbone for magnetic.
    #[default]
    Chapter,
    /// The closest point of the continuous backbone, for both methods.
    Backbone,
    /// The closest of the points subjected to potentials (`psp_per_segment` per segment), for both
    /// methods: the like-for-like comparison with the electric method's point set.
    Psp,
}

/// Which approach of the body the safety filter's rows bound: the commanded one (`a . u`, the
/// model's) or, besides, the measured one (`a . (u + d)`, `d` the estimate's rate minus the
/// command, [`crate::navigation::Navigator::set_rate_mismatch`]). On the model's own plant `d` is
/// only the estimator's noise; on a plant that does not move as the model (a Cosserat rod, a
/// physical robot) it is the motion the command does not account for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "lowercase"))]
pub enum MeasuredApproach {
    /// "always" where the scenario's plant is not the constant-curvature model (`[plant] model`),
    /// "adapted" on it and wherever no plant is named (the ROS node, a bare supervisor).
    #[default]
    Auto,
    /// Once the innovations have shown model error (the estimator's process noise adapted).
    Adapted,
    /// From the first trusted estimate on.
    Always,
}

impl MeasuredApproach {
    pub const ALL: [MeasuredApproach; 3] = [MeasuredApproach::Auto, MeasuredApproach::Adapted, MeasuredApproach::Always];

    pub fn parse(s: &str) -> Result<MeasuredApproach> {
        MeasuredApproach::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| invalid("measured_approach", "one of \"auto\", \"adapted\", \"always\"", format!("{s:?}")))
    }

    pub fn name(&self) -> &'static str {
        match self {
            MeasuredApproach::Auto => "auto",
            MeasuredApproach::Adapted => "adapted",
            MeasuredApproach::Always => "always",
        }
    }

    /// `Auto` resolved for a plant that is (`true`) or is not the navigator's own model.
    pub fn resolved(self, plant_is_model: bool) -> MeasuredApproach {
        match self {
            MeasuredApproach::Auto if plant_is_model => MeasuredApproach::Adapted,
            MeasuredApproach::Auto => MeasuredApproach::Always,
            m => m,
        }
    }
}

impl Profile {
    pub const ALL: [Profile; 2] = [Profile::Project, Profile::Published];

    pub fn parse(s: &str) -> Result<Profile> {
        Profile::ALL.into_iter().find(|p| p.name() == s).ok_or_else(|| invalid("profile", "one of \"project\", \"published\"", format!("{s:?}")))
    }

    pub fn name(&self) -> &'static str {
        match self {
            Profile::Project => "project",
            Profile::Published => "published",
        }
    }
}

impl ContactPoints {
    pub const ALL: [ContactPoints; 3] = [ContactPoints::Chapter, ContactPoints::Backbone, ContactPoints::Psp];

    pub fn parse(s: &str) -> Result<ContactPoints> {
        ContactPoints::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| invalid("contact_points", "one of \"chapter\", \"backbone\", \"psp\"", format!("{s:?}")))
    }

    pub fn name(&self) -> &'static str {
        match self {
            ContactPoints::Chapter => "chapter",
            ContactPoints::Backbone => "backbone",
            ContactPoints::Psp => "psp",
        }
    }
}

/// Largest number of points subjected to potentials per segment (bounds the allocation).
pub const MAX_PSP_PER_SEGMENT: usize = 1000;

/// The slack bound where the plant is not the navigator's own model \[m\] (`slack_band`
/// absent): on the cosserat-static rod (seed 11, 180 cases) it took the collisions from 13 to 0
/// at one goal held fewer; on the model's own plant the same rows cost goals (90 -> 78 held of
/// 90), so it is off there.
pub const PHYSICAL_SLACK_BAND: f64 = 3e-4;

/// The escape planner where the plant is not the navigator's own model (`escape` absent): off.
/// Its plans are tendon-space paths of the model, which the rod does not follow (the estimate
/// stalls short of a waypoint, the planner plans again and the tip wanders); on the
/// cosserat-static rod (seed 11, 180 cases, the slack bound on) it held 105 goals against 136
/// without, 0 collisions either way.
pub const PHYSICAL_ESCAPE: bool = false;

/// The gains of section 11.3, tuned for the default robot at dt = 0.01 s (the `[navigator]`
/// table of a scenario file).
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(deny_unknown_fields, default))]
pub struct NavigatorConfig {
    pub method: Method,
    pub priority: Priority,
    /// Attractive gain k of eq. 11.11 \[1/s\].
    pub gain: f64,
    /// Largest attractive tip speed \[m/s\].
    pub max_tip_speed: f64,
    /// Electric gain eta of eq. 11.12 \[m^4/s\].
    pub eta: f64,
    /// Electric influence distance rho_0 \[m\].
    pub rho0: f64,
    /// Points subjected to potentials per segment.
    pub psp_per_segment: usize,
    /// Magnetic gain c of eq. 11.18 \[m^4/s\].
    pub c: f64,
    /// Magnetic influence distance r_b of eq. 11.26 \[m\].
    pub rb: f64,
    /// Largest repulsive speed \[m/s\].
    pub max_repulsive_speed: f64,
    /// Sine of the angle between r_o and l_a below which the 90-degree shadow current is used.
    pub collinear_tol: f64,
    /// Damping of the pseudo-inverses near singularities \[m\].
    pub damping: f64,
    /// Safety filter: below this clearance \[m\] the command may not move the closest body point
    /// toward the obstacle faster than `barrier_rate * (clearance - barrier_margin)`; 0 disables.
    pub barrier_distance: f64,
    /// Clearance the safety filter keeps \[m\].
    pub barrier_margin: f64,
    /// Rate of the barrier's allowed approach \[1/s\].
    pub barrier_rate: f64,
    /// Anti-windup: where the commanded tendon deviations (the integral of the rates sent) run
    /// ahead of the estimate by more than this \[m\], the rate may not drive them further apart
    /// and unwinds the excess (see [`crate::navigation::Navigator::set_command_lag`]); 0 (the
    /// default) disables.
    pub windup_band: f64,
    /// Slack bound \[m\]: no command lets a tendon's commanded length (the commanded deviations
    /// summed over the segments it runs through) exceed its estimated path length by more than
    /// this, and an excess unwinds over [`crate::navigation::UNWIND_TIME`] (rows of the safety
    /// filter's QP, dropped where they and the barrier rows cannot hold together; the guarded tip
    /// task is fitted to their caps, [`crate::navigation::slack::caps`], so that the tip velocity
    /// a held tendon no longer gives is asked of the others). A tendon
    /// commanded longer than its path carries no tension: lengthening it further moves nothing
    /// and leaves dead time before it pulls again (the rod's slack tendons). 0 disables; absent
    /// (None, the default): resolved for the plant, [`PHYSICAL_SLACK_BAND`] where the scenario's
    /// plant is not the constant-curvature model and off on it and wherever no plant is named
    /// (the ROS node, a bare navigator), as `measured_approach = "auto"` is.
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub slack_band: Option<f64>,
    /// Which approach the barrier rows bound: "auto" (default), "adapted" or "always"
    /// ([`MeasuredApproach`]).
    pub measured_approach: MeasuredApproach,
    /// Feed the goal's velocity forward (for moving goals).
    pub feedforward: bool,
    /// "project" (default): with the safety filter and the repulsive speed cap; "published": the
    /// chapter's methods alone (see [`Profile`]).
    pub profile: Profile,
    /// Body points of the contributing pair: "chapter" (default: PSPs for electric, continuous
    /// backbone for magnetic), "backbone" or "psp" (the same set for both methods).
    pub contact_points: ContactPoints,
    /// Guard the body while the estimate is not trusted (docs/safety.md "Safe mode"); false:
    /// zero rates whatever approaches.
    pub safe_mode: bool,
    /// Safe mode retreats from obstacles closer than this to the body \[m\].
    pub safe_distance: f64,
    /// Guarded: when the tip stalls away from the goal, plan a tendon-space path (anytime
    /// RRT-Connect, [`super::escape`]) and follow it through the safety filter; false: the
    /// reactive command alone. Absent (None, the default): resolved for the plant, on where the
    /// plant is the constant-curvature model or none is named (the ROS node, a bare navigator)
    /// and off on other plants ([`PHYSICAL_ESCAPE`]).
    #[cfg_attr(feature = "serde", serde(skip_serializing_if = "Option::is_none"))]
    pub escape: Option<bool>,
    /// Guarded: keep the null-space avoidance a null-space motion at the tendon limits
    /// ([`super::guarded::fit_null_space`]); false: the rate box clips it and the tip may give way.
    pub fit_null_space: bool,
    /// Guarded: keep the tip task inside the tendon limits ([`super::attraction::fit_task`]): a
    /// tendon it would drive past its deviation limit is held there and its share of the tip
    /// velocity taken over by the others; false (default): the limit clips it.
    pub fit_task: bool,
    /// Guarded: the null-space avoidance is scaled (direction kept, so it stays a null-space
    /// motion) until no tendon's share exceeds this fraction of its rate limit (default 1); 0: unscaled.
    /// Why: near the base a body point barely moves with the tendons, so the damped
    /// pseudo-inverse turns a small avoidance velocity into rates far past every limit, and
    /// clipping or holding them all at the box edge leaves nothing to keep the tip still.
    pub null_space_rate: f64,
    /// Guarded: within this tip error of the goal \[m\] the null-space avoidance is off, fading
    /// in linearly up to twice it ([`super::guarded::near_goal_weight`]); the safety filter
    /// alone guards the body there. 0 (default): on everywhere.
    pub null_space_goal_radius: f64,
    /// Guarded: where the safety filter takes back the null-space avoidance by rates that move
    /// the tip off the task's velocity by more than the task's own speed beyond what the filtered
    /// tip task alone does, the tick's command is the filtered tip task alone
    /// ([`super::guarded::avoidance_costs_tip`]); true by default; false: the filtered sum always.
    pub yield_avoidance: bool,
}

impl Default for NavigatorConfig {
    fn default() -> Self {
        NavigatorConfig {
            method: Method::Guarded,
            priority: Priority::Sum,
            gain: 3.0,
            max_tip_speed: 0.08,
            eta: 2e-6,
            rho0: 0.04,
            psp_per_segment: 5,
            c: 2e-6,
            rb: 0.04,
            max_repulsive_speed: 0.05,
            collinear_tol: 0.02,
            damping: 0.002,
            barrier_distance: 0.02,
            barrier_margin: 0.004,
            barrier_rate: 2.0,
            // 1.5x the largest lag of the command integral behind the estimate measured on the
            // constant-curvature plant (1.0 mm over 90 benchmark cases: the estimate's own
            // error), so it does not act there; the rod's lags reach centimetres.
            // Off: on the model's own plant outlier-driven estimate jumps trip it (fault table:
            // outliers-30 collided with it at 1.5 mm), and on the rod it bought 1 goal in 60.
            windup_band: 0.0,
            slack_band: None,
            measured_approach: MeasuredApproach::Auto,
            feedforward: true,
            profile: Profile::Project,
            contact_points: ContactPoints::Chapter,
            safe_mode: true,
            safe_distance: 0.02,
            escape: None,
            fit_null_space: true,
            // Off by default (opt-in): on the committed chapter and hard cases it gained no goal
            // and lost two (docs/navigator.md).
            fit_task: false,
            // The scaling alone: with the fade too (0.01) near-base goals held as well, but the hard
            // bench lost 28 sweep-in and 12 pocket goals of 1112 each (docs/navigator.md).
            null_space_rate: 1.0,
            null_space_goal_radius: 0.0,
            // Independent families, tuning seeds 4242 and 5151 (100 cases each of random-robots,
            // near-base, random-clouds): 12 more goals held (600 runs), none lost, 0 collisions
            // either way. The committed tables are measured with it (docs/benchmark.md).
            yield_avoidance: true,
        }
    }
}

impl NavigatorConfig {
    /// Checks every value; the error names the key (as in the `[navigator]` table).
    pub fn validate(&self) -> Result<()> {
        check_non_negative("gain", self.gain)?;
        check_positive("max_tip_speed", self.max_tip_speed)?;
        check_non_negative("eta", self.eta)?;
        check_positive("rho0", self.rho0)?;
        if !(1..=MAX_PSP_PER_SEGMENT).contains(&self.psp_per_segment) {
            return Err(invalid("psp_per_segment", format!("a count in [1, {MAX_PSP_PER_SEGMENT}]"), self.psp_per_segment));
        }
        check_non_negative("c", self.c)?;
        check_positive("rb", self.rb)?;
        check_positive("max_repulsive_speed", self.max_repulsive_speed)?;
        check_non_negative("collinear_tol", self.collinear_tol)?;
        check_non_negative("damping", self.damping)?;
        check_non_negative("barrier_distance", self.barrier_distance)?;
        check_non_negative("barrier_margin", self.barrier_margin)?;
        check_non_negative("barrier_rate", self.barrier_rate)?;
        check_non_negative("windup_band", self.windup_band)?;
        if let Some(band) = self.slack_band {
            check_non_negative("slack_band", band)?;
        }
        check_positive("safe_distance", self.safe_distance)?;
        check_non_negative("null_space_rate", self.null_space_rate)?;
        check_non_negative("null_space_goal_radius", self.null_space_goal_radius)?;
        if self.profile == Profile::Published && self.method == Method::Guarded {
            return Err(invalid("profile", "\"project\" for method = \"guarded\" (\"published\" runs a chapter method as published)", "\"published\""));
        }
        if self.profile == Profile::Published && self.priority != Priority::Sum {
            return Err(invalid("priority", "\"sum\" (eq. 11.14) with profile = \"published\"", "\"nullspace\""));
        }
        Ok(())
    }

    /// Whether the safety filter runs: the project profile, a barrier distance, a repulsive method.
    pub fn safety_filter_on(&self) -> bool {
        self.profile == Profile::Project && self.barrier_distance > 0.0 && self.method != Method::None
    }

    /// Largest repulsive speed \[m/s\]: `max_repulsive_speed`, or unbounded for the published
    /// profile (the tendon rate limit then bounds the command).
    pub fn repulsion_cap(&self) -> f64 {
        match self.profile {
            Profile::Project => self.max_repulsive_speed,
            Profile::Published => f64::INFINITY,
        }
    }

    /// Whether the contributing pair is the closest PSP (else the closest backbone point).
    pub fn uses_psp(&self) -> bool {
        match self.contact_points {
            ContactPoints::Chapter => self.method == Method::Electric,
            ContactPoints::Backbone => false,
            ContactPoints::Psp => true,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_gains_are_named() {
        NavigatorConfig::default().validate().unwrap();
        let bad = [
            NavigatorConfig { gain: -1.0, ..Default::default() },
            NavigatorConfig { rho0: 0.0, ..Default::default() },
            NavigatorConfig { rb: -1.0, ..Default::default() },
            NavigatorConfig { max_tip_speed: -5.0, ..Default::default() },
            NavigatorConfig { damping: f64::NAN, ..Default::default() },
            NavigatorConfig { psp_per_segment: 1_000_000_000, ..Default::default() },
        ];
        let keys = ["gain", "rho0", "rb", "max_tip_speed", "damping", "psp_per_segment"];
        for (cfg, key) in bad.iter().zip(keys) {
            let e = cfg.validate().unwrap_err().to_string();
            assert!(e.starts_with(&format!("{key}: expected")), "{e}");
        }
    }

    #[test]
    fn published_profile_drops_the_filter_and_the_cap() {
        let cfg = NavigatorConfig { profile: Profile::Published, method: Method::Magnetic, ..Default::default() };
        cfg.validate().unwrap();
        let e = NavigatorConfig { profile: Profile::Published, ..Default::default() }.validate().unwrap_err().to_string();
        assert!(e.starts_with("profile: expected"), "{e}");
        assert!(!cfg.safety_filter_on() && cfg.repulsion_cap() == f64::INFINITY);
        let project = NavigatorConfig::default();
        assert!(project.safety_filter_on() && project.repulsion_cap() == project.max_repulsive_speed);
        let e = NavigatorConfig { priority: Priority::Nullspace, ..cfg }.validate().unwrap_err().to_string();
        assert!(e.starts_with("priority: expected \"sum\""), "{e}");
    }

    #[test]
    fn contact_points_select_the_point_set() {
        let on = |method, contact_points| NavigatorConfig { method, contact_points, ..Default::default() }.uses_psp();
        assert!(on(Method::Electric, ContactPoints::Chapter) && !on(Method::Magnetic, ContactPoints::Chapter));
        assert!(on(Method::Magnetic, ContactPoints::Psp) && !on(Method::Electric, ContactPoints::Backbone));
        for p in ContactPoints::ALL {
            assert_eq!(ContactPoints::parse(p.name()).unwrap(), p);
        }
        for p in Profile::ALL {
            assert_eq!(Profile::parse(p.name()).unwrap(), p);
        }
        assert!(Profile::parse("paper").unwrap_err().to_string().starts_with("profile: expected"));
    }

    #[test]
    fn method_names_round_trip() {
        for m in Method::ALL {
            assert_eq!(Method::parse(m.name()).unwrap(), m);
        }
        assert!(Method::parse("magnet").unwrap_err().to_string().starts_with("method: expected"));
    }
}
