//! The reactive navigator of section 11.3: attraction at the tip ([`attraction`]) plus the
//! repulsion of the contributing body-point/obstacle pair, electric or magnetic ([`repulsion`]),
//! mapped to tendon rates by eq. 11.14, then the safety filter ([`safety`]) and the tendon limits.

pub mod active_set;
pub mod attraction;
pub mod config;
pub mod escape;
pub mod guarded;
pub mod margin;
pub mod qp;
pub mod repulsion;
pub mod rrt;
pub mod safe;
pub mod safety;
pub mod slack;
pub mod supervisor;

use nalgebra::Vector3;

pub use config::{ContactPoints, MeasuredApproach, Method, NavigatorConfig, Priority, Profile, MAX_PSP_PER_SEGMENT};
pub use supervisor::Supervisor;

use crate::control::{deviation_box_within, limit_rates, rate_box_within};
use crate::error::{check_coordinates, check_finite, check_len, invalid, Error, Result};
use crate::kinematics::Robot;
use crate::obstacles::{closest_contacts, Contact, Obstacles};

/// Band at the tendon deviation limits that the guarded navigator's safety filter does not plan
/// into \[m\] (about ten times the estimate's tendon error at 1 mm sensor noise).
pub const LIMIT_BAND: f64 = 2e-4;

/// What the navigator did with a command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Normal navigation on a trusted estimate.
    #[default]
    Navigate,
    /// Safe mode, nothing near: zero rates.
    Hold,
    /// Safe mode, an obstacle near: backing the body away (tip task off).
    Retreat,
}

impl Mode {
    pub fn name(&self) -> &'static str {
        match self {
            Mode::Navigate => "navigate",
            Mode::Hold => "hold",
            Mode::Retreat => "retreat",
        }
    }
}

/// What one command did, for logging and tests.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandInfo {
    /// Attractive tip velocity \[m/s\].
    pub v_goal: Vector3<f64>,
    /// Repulsive velocity of the contributing body point \[m/s\].
    pub v_obs: Vector3<f64>,
    /// The contributing pair (closest PSP for electric, closest backbone point for magnetic).
    pub contact: Option<Contact>,
    /// Whether the safety filter changed the command.
    pub filtered: bool,
    /// The safety barriers could not all hold together: the command is the least-violating one.
    pub infeasible: bool,
    /// Barrier rows the safety filter enforced this tick.
    pub barriers: usize,
    /// The guarded navigator is following an escape plan in tendon space.
    pub escaping: bool,
    /// Navigate, or safe mode's hold or retreat.
    pub mode: Mode,
    /// The margin the barrier rows kept \[m\]: `barrier_margin`, or the estimate's error bound
    /// when that is larger ([`Navigator::set_estimate_error`]; cloud rows add their sampling term).
    pub margin: f64,
}

impl CommandInfo {
    /// The report of a tick in `mode` with the attractive velocity `v_goal` \[m/s\], before
    /// avoidance and the safety filter have said anything.
    fn start(mode: Mode, v_goal: Vector3<f64>, margin: f64) -> Self {
        CommandInfo { v_goal, v_obs: Vector3::zeros(), contact: None, filtered: false, infeasible: false, barriers: 0, escaping: false, mode, margin }
    }
}

/// Reactive navigator: a validated [`NavigatorConfig`], a goal, and the robot it commands.
#[derive(Debug, Clone)]
pub struct Navigator {
    robot: Robot,
    config: NavigatorConfig,
    pub goal: Vector3<f64>,
    pub goal_velocity: Vector3<f64>,
    dt: f64,
    psp: Vec<f64>,
    dense: Vec<f64>,
    escape: escape::Escape,
    last_goal: Vector3<f64>,
    qp_solver: qp::Solver,
    estimate_error: f64,
    /// Per tendon: held fixed (stuck); empty: none.
    frozen: Vec<bool>,
    /// Commanded tendon deviations minus the estimate (3N) \[m\]; empty: not known.
    lag: Vec<f64>,
    /// The estimate's rate minus the commanded rate (3N) \[m/s\]; empty: none measured.
    mismatch: Vec<f64>,
}

/// Time over which the anti-windup unwinds a command's excess lag \[s\].
pub const UNWIND_TIME: f64 = 0.5;

impl Navigator {
    /// A navigator for `robot` heading for `goal` \[m\], commanding every `dt` \[s\].
    pub fn new(robot: Robot, config: NavigatorConfig, goal: Vector3<f64>, dt: f64) -> Result<Self> {
        config.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(invalid("dt", "a positive finite tick length [s]", dt));
        }
        check_coordinates("goal", goal.as_slice())?;
        let n = robot.n_segments();
        // PSPs: `psp_per_segment` points evenly spread along each segment, its tip included.
        let m = config.psp_per_segment;
        let psp = (0..n).flat_map(|i| (1..=m).map(move |k| i as f64 + k as f64 / m as f64)).collect();
        let dense = robot.backbone_sigmas(10);
        Ok(Navigator {
            robot,
            config,
            goal,
            goal_velocity: Vector3::zeros(),
            dt,
            psp,
            dense,
            escape: escape::Escape::default(),
            last_goal: goal,
            qp_solver: qp::Solver::default(),
            estimate_error: 0.0,
            frozen: Vec::new(),
            lag: Vec::new(),
            mismatch: Vec::new(),
        })
    }

    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// The settings (validated at construction).
    pub fn config(&self) -> &NavigatorConfig {
        &self.config
    }

    /// Tick length \[s\].
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// Chooses the solver of the guarded safety filter's hard program (default
    /// [`qp::Solver::ActiveSet`]; Clarabel for comparison). The answers agree within the
    /// solvers' tolerance, not bit for bit.
    pub fn set_qp_solver(&mut self, solver: qp::Solver) {
        self.qp_solver = solver;
    }

    /// Body coordinates of the points subjected to potentials.
    pub fn psp_sigmas(&self) -> &[f64] {
        &self.psp
    }

    /// The bound on the estimated backbone's position error \[m\] that the barrier rows allow for
    /// from the next command on: their margin is the larger of it and `barrier_margin` (the
    /// supervisor sets it every trusted tick from the estimator's covariance, [`margin`]).
    pub fn set_estimate_error(&mut self, error: f64) -> Result<()> {
        if !(error.is_finite() && error >= 0.0) {
            return Err(invalid("estimate_error", "a non-negative finite distance [m]", error));
        }
        self.estimate_error = error;
        Ok(())
    }

    /// The tendons to hold fixed from the next command on (3N; all false or empty: none): their
    /// columns leave every Jacobian the command is planned with, their rate bounds in the safety
    /// filter's box are 0 and their rates are exactly 0 (the supervisor sets them from the
    /// estimator's stuck tendons).
    pub fn set_frozen(&mut self, frozen: &[bool]) -> Result<()> {
        let n3 = self.robot.n_tendons();
        if !frozen.is_empty() && frozen.len() != n3 {
            return Err(invalid("frozen", format!("{n3} flags (one per tendon) or none"), frozen.len()));
        }
        self.frozen.clear();
        if frozen.iter().any(|f| *f) {
            self.frozen.extend_from_slice(frozen);
        }
        Ok(())
    }

    /// The tendons held fixed (empty: none).
    pub fn frozen(&self) -> &[bool] {
        &self.frozen
    }

    /// How far the commanded tendon deviations (the integral of the rates sent to the robot's
    /// tendon controllers) are ahead of the estimate (3N) \[m\], for the next command (the
    /// supervisor sets it every trusted tick; an empty slice forgets it). Where a lag exceeds
    /// `windup_band` the command's rate box allows no rate that widens it and asks for one that
    /// unwinds the excess over [`UNWIND_TIME`]: a rod whose tendon went slack, or that does not
    /// shorten as the model's `s = L + mean(q)` says, is not commanded further into it.
    pub fn set_command_lag(&mut self, lag: &[f64]) -> Result<()> {
        if !lag.is_empty() {
            check_len("lag", lag, self.robot.n_tendons())?;
            check_finite("lag", lag)?;
        }
        self.lag.clear();
        self.lag.extend_from_slice(lag);
        Ok(())
    }

    /// How the robot's tendons moved against what they were commanded (3N) \[m/s\]: the
    /// estimate's rate minus the commanded rate, smoothed (the supervisor sets it while the
    /// estimator's innovations say the plant is not the model; an empty slice forgets it). The
    /// barrier rows then bound the measured approach: a row `a . u <= bound` becomes
    /// `a . u <= bound - max(0, a . mismatch)`, so a body that approaches faster than its command
    /// says is held back by that much more (never less).
    pub fn set_rate_mismatch(&mut self, mismatch: &[f64]) -> Result<()> {
        if !mismatch.is_empty() {
            check_len("mismatch", mismatch, self.robot.n_tendons())?;
            check_finite("mismatch", mismatch)?;
        }
        self.mismatch.clear();
        self.mismatch.extend_from_slice(mismatch);
        Ok(())
    }

    /// The rate mismatch the barrier rows allow for (3N) \[m/s\]; empty: the commanded approach
    /// alone ([`Navigator::set_rate_mismatch`]).
    pub fn rate_mismatch(&self) -> &[f64] {
        &self.mismatch
    }

    /// The rate box of a command on `q`: the tendon limits' (within `LIMIT_BAND`) narrowed by
    /// the anti-windup ([`Navigator::set_command_lag`]), and 0 for a frozen tendon.
    fn rate_box(&self, q: &[f64]) -> Vec<(f64, f64)> {
        let mut b = rate_box_within(&self.robot, q, self.dt, LIMIT_BAND);
        let band = self.config.windup_band;
        if band > 0.0 && self.lag.len() == b.len() {
            for ((lo, hi), &lag) in b.iter_mut().zip(&self.lag) {
                if lag > band {
                    *hi = hi.min(-(lag - band) / UNWIND_TIME).max(*lo);
                } else if lag < -band {
                    *lo = lo.max((-lag - band) / UNWIND_TIME).min(*hi);
                }
            }
        }
        for (bj, _) in b.iter_mut().zip(&self.frozen).filter(|(_, f)| **f) {
            *bj = (0.0, 0.0);
        }
        b
    }

    /// Writes exactly zero rates for the frozen tendons.
    fn hold_frozen(&self, out: &mut [f64]) {
        for (o, _) in out.iter_mut().zip(&self.frozen).filter(|(_, f)| **f) {
            *o = 0.0;
        }
    }

    /// The barrier rows as the robot will answer them: a tendon whose command lags its estimate
    /// beyond `windup_band` (a slack tendon, or one pulling against a rod that does not shorten)
    /// does not move the body as the model says, so the rows do not count on its rate (its
    /// column is zeroed): the others must keep the approach within the bound.
    fn discount_lagging(&self, rows: &mut [safety::Barrier]) {
        if self.mismatch.len() == self.robot.n_tendons() {
            for row in rows.iter_mut() {
                let extra: f64 = row.a.iter().zip(&self.mismatch).map(|(a, d)| a * d).sum();
                row.bound -= extra.max(0.0);
            }
        }
        let band = self.config.windup_band;
        if band <= 0.0 || self.lag.len() != self.robot.n_tendons() || !self.lag.iter().any(|l| l.abs() > band) {
            return;
        }
        for row in rows.iter_mut() {
            for (a, l) in row.a.iter_mut().zip(&self.lag) {
                if l.abs() > band {
                    *a = 0.0;
                }
            }
            row.aa = row.a.iter().map(|v| v * v).sum();
        }
    }

    /// The slack rows of this tick ([`slack::rows`]); empty when `slack_band` is off or no lag is
    /// known.
    fn slack_rows(&self) -> Vec<safety::Barrier> {
        slack::rows(&self.lag, self.config.slack_band.unwrap_or(0.0), self.dt, self.robot.n_tendons())
    }

    /// The safety filter's QP with the slack rows `slack` ([`Navigator::slack_rows`]) beside the
    /// barrier rows; where they cannot all hold together, the barrier rows alone (the obstacles
    /// come first, slack costs only dead time).
    fn filter_with_slack(&self, out: &mut [f64], rows: &[safety::Barrier], slack: &[safety::Barrier], bx: &[(f64, f64)]) -> qp::QpOutcome {
        if slack.is_empty() {
            return qp::filter_with(out, rows, bx, self.qp_solver);
        }
        let nominal = out.to_vec();
        let all: Vec<safety::Barrier> = rows.iter().chain(slack).cloned().collect();
        let outcome = qp::filter_with(out, &all, bx, self.qp_solver);
        if !(outcome.infeasible || outcome.failed) {
            return qp::QpOutcome { rows: rows.len(), ..outcome };
        }
        out.copy_from_slice(&nominal);
        qp::filter_with(out, rows, bx, self.qp_solver)
    }

    /// Brings every rate whose tendon's lag exceeds `windup_band` within its anti-windup bound
    /// (the part of [`Navigator::rate_box`] that is not the limits'); whether any changed.
    fn unwind(&self, out: &mut [f64]) -> bool {
        let band = self.config.windup_band;
        let mut changed = false;
        if band > 0.0 && self.lag.len() == out.len() {
            for (u, &lag) in out.iter_mut().zip(&self.lag) {
                let v = if lag > band {
                    u.min(-(lag - band) / UNWIND_TIME)
                } else if lag < -band {
                    u.max((-lag - band) / UNWIND_TIME)
                } else {
                    *u
                };
                changed |= v != *u;
                *u = v;
            }
        }
        changed
    }

    /// The margin the barrier rows keep \[m\] (see [`Navigator::set_estimate_error`]).
    pub fn margin(&self) -> f64 {
        self.config.barrier_margin.max(self.estimate_error)
    }

    /// The settings of this command: the validated ones with the run-time margin.
    fn tick_config(&self) -> NavigatorConfig {
        NavigatorConfig { barrier_margin: self.margin(), ..self.config.clone() }
    }

    /// Sets the goal \[m\] and its velocity \[m/s\]; both must be finite.
    pub fn set_goal(&mut self, goal: Vector3<f64>, velocity: Vector3<f64>) -> Result<()> {
        check_coordinates("goal", goal.as_slice())?;
        check_coordinates("goal_velocity", velocity.as_slice())?;
        self.goal = goal;
        self.goal_velocity = velocity;
        Ok(())
    }

    /// Tendon rates `u` (3N, written into `out`) for the (estimated) state `q` among `obstacles`.
    ///
    /// The guarded method keeps a little state across ticks (its progress monitor and escape
    /// plan), hence `&mut self`.
    pub fn command(&mut self, q: &[f64], obstacles: &Obstacles, out: &mut [f64]) -> Result<CommandInfo> {
        self.robot.check_q("q", q)?;
        let n3 = self.robot.n_tendons();
        if out.len() != n3 {
            return Err(invalid("out", format!("{n3} values"), out.len()));
        }
        let cfg = &self.tick_config();
        let frames = self.robot.frames(q, true);
        let task = attraction::attract(&self.robot, &frames, cfg, &self.goal, &self.goal_velocity, &self.frozen, out);
        // This tick's slack rows, for the tip task's fit and the filter (empty off the rod).
        let slack_rows = self.slack_rows();
        if cfg.method == Method::Guarded && cfg.fit_task {
            let bx = deviation_box_within(&self.robot, q, self.dt, LIMIT_BAND);
            attraction::fit_task(&task.jac, n3, cfg.damping, &task.v_goal, &bx, out);
        } else if cfg.method == Method::Guarded {
            // The slack rows alone would take a slack tendon's lengthening out of the task and
            // leave the tip stalled (the rod does not bend by slackening); fitted, the tip
            // velocity it no longer gives is asked of the tendons that pull, except those already
            // pulled far past their paths (more pull there only compresses the rod).
            if let Some(caps) = slack::caps(&slack_rows, n3) {
                let mut bx = deviation_box_within(&self.robot, q, self.dt, LIMIT_BAND);
                for ((lo, hi), cap) in bx.iter_mut().zip(&caps) {
                    *hi = hi.min(*cap).max(*lo);
                }
                for (b, held) in bx.iter_mut().zip(slack::pulled(&self.lag, slack::PULL_LIMIT, n3)) {
                    if held {
                        b.0 = 0.0;
                    }
                }
                attraction::fit_task(&task.jac, n3, cfg.damping, &task.v_goal, &bx, out);
            }
        }

        // The closest point of the continuous backbone to each obstacle: the magnetic method's
        // contributing point and what the safety filter guards.
        let contacts: Vec<Contact> = closest_contacts(&self.robot, &frames, obstacles, &self.dense, true);
        let mut info = CommandInfo::start(Mode::Navigate, task.v_goal, cfg.barrier_margin);
        // The tip task's rates before the avoidance was added (where it added any): what the
        // command gives way to where the filter turns the avoidance into tip motion.
        let mut task_only: Option<Vec<f64>> = None;
        if cfg.method == Method::Guarded {
            // A new goal (not one moving along a trajectory) restarts the progress monitor.
            if (self.goal - self.last_goal).norm() > escape::GOAL_JUMP {
                self.escape.reset();
            }
            self.last_goal = self.goal;
            let tip_error = (task.tip.p - self.goal).norm();
            let clear = cfg.barrier_margin + escape::PATH_SLACK;
            let target =
                if cfg.escape.unwrap_or(true) { self.escape.update(&self.robot, q, &self.goal, tip_error, obstacles, clear, &self.frozen) } else { None };
            if let Some(target) = target {
                escape::track(&self.robot, q, target, out);
                info.escaping = true;
            } else {
                let bx = cfg.fit_null_space.then(|| self.rate_box(q));
                let before = cfg.yield_avoidance.then(|| out.to_vec());
                let (v, c) = guarded::avoid(&self.robot, &frames, cfg, &task, &self.goal, &contacts, bx.as_deref(), &self.frozen, out);
                info.v_obs = v;
                info.contact = c;
                task_only = before.filter(|b| b.as_slice() != &out[..]);
            }
        } else if let Some(c) = repulsion::contributing_pair(&self.robot, &frames, obstacles, cfg, &self.psp, &contacts) {
            info.v_obs = repulsion::repel(&self.robot, &frames, cfg, &task, &self.goal, &c, out);
            info.contact = Some(c);
        }

        if cfg.safety_filter_on() {
            let every_minimum = cfg.method == Method::Guarded;
            let guarded = safety::guarded_pairs_with(&self.robot, &frames, obstacles, &self.dense, &contacts, every_minimum, cfg.barrier_margin);
            let (mut rows, unmet) = safety::barriers_counted(&self.robot, &frames, obstacles, cfg, &guarded);
            self.discount_lagging(&mut rows);
            info.barriers = rows.len();
            if cfg.method == Method::Guarded {
                limit_rates(&self.robot, q, self.dt, out);
                // The box leaves a band at the tendon limits: the command is planned on the estimate.
                let bx = self.rate_box(q);
                let mut outcome = self.filter_with_slack(out, &rows, &slack_rows, &bx);
                if let Some(mut alone) = task_only.filter(|_| outcome.filtered) {
                    limit_rates(&self.robot, q, self.dt, &mut alone);
                    let alone_outcome = self.filter_with_slack(&mut alone, &rows, &slack_rows, &bx);
                    let sound = !(alone_outcome.infeasible || alone_outcome.failed);
                    if sound && guarded::avoidance_costs_tip(&task.jac, n3, &task.v_goal, out, &alone) {
                        out.copy_from_slice(&alone);
                        outcome = alone_outcome;
                    }
                }
                info.filtered = outcome.filtered;
                info.infeasible = outcome.infeasible || outcome.failed || unmet > 0;
            } else {
                info.filtered = safety::enforce(&self.robot, q, self.dt, &rows, out);
                info.infeasible = unmet > 0;
            }
        }
        limit_rates(&self.robot, q, self.dt, out);
        if self.unwind(out) {
            limit_rates(&self.robot, q, self.dt, out);
        }
        self.hold_frozen(out);
        if out.iter().any(|v| !v.is_finite()) {
            out.iter_mut().for_each(|v| *v = 0.0);
            return Err(Error::Numerical("navigator command".into()));
        }
        Ok(info)
    }

    /// Safe mode (docs/safety.md "Safe mode"): the command while the estimate is not trusted,
    /// on `q`, the dead-reckoned state (the last trusted estimate integrated with the commands
    /// since). Zero rates (hold) while nothing is near; else the tip task is off and the body
    /// retreats ([`safe::retreat`]) through the guarded navigator's safety filter. With
    /// `safe_mode = false`, always zero rates.
    pub fn safe_command(&mut self, q: &[f64], obstacles: &Obstacles, out: &mut [f64]) -> Result<CommandInfo> {
        self.safe_command_with(q, obstacles, out, false)
    }

    /// [`Navigator::safe_command`]; with `approaching_only` (the start, before the estimate was
    /// ever trusted: `q` is then the initial estimate, not a dead-reckoned trusted one) the body
    /// moves only for the obstacles sensed to approach ([`safe::approaching`]): it retreats from
    /// them alone, every obstacle's rows guarding that retreat; the others are held still for
    /// (the robot is at rest, and moving on an estimate known to be untrustworthy would move it
    /// for nothing).
    pub fn safe_command_with(&mut self, q: &[f64], obstacles: &Obstacles, out: &mut [f64], approaching_only: bool) -> Result<CommandInfo> {
        self.robot.check_q("q", q)?;
        let n3 = self.robot.n_tendons();
        if out.len() != n3 {
            return Err(invalid("out", format!("{n3} values"), out.len()));
        }
        out.iter_mut().for_each(|v| *v = 0.0);
        let mut info = CommandInfo::start(Mode::Hold, Vector3::zeros(), self.margin());
        // The progress monitor restarts when navigation resumes.
        self.escape.reset();
        if !self.config.safe_mode || obstacles.is_empty() {
            return Ok(info);
        }
        let cfg = &self.tick_config();
        let frames = self.robot.frames(q, true);
        let contacts: Vec<Contact> = closest_contacts(&self.robot, &frames, obstacles, &self.dense, true);
        let guarded = safety::guarded_pairs_with(&self.robot, &frames, obstacles, &self.dense, &contacts, true, cfg.barrier_margin);
        let (rows, unmet) = if cfg.barrier_distance > 0.0 { safety::barriers_counted(&self.robot, &frames, obstacles, cfg, &guarded) } else { (Vec::new(), 0) };
        // What the body retreats from: every obstacle, or at the start only the approaching ones
        // (every obstacle's rows still guard the retreat itself).
        let mut retreat_from = contacts.clone();
        let active = if approaching_only {
            let approaching: Vec<bool> = contacts.iter().enumerate().map(|(g, c)| safe::approaching(obstacles, g, c)).collect();
            for (c, a) in retreat_from.iter_mut().zip(&approaching) {
                if !a {
                    c.clearance = f64::INFINITY;
                }
            }
            // Active when an approaching obstacle is within safe_distance or has a row of its own
            // (its rows are a subset of `rows`: none there, none here).
            retreat_from.iter().any(|c| c.clearance < cfg.safe_distance)
                || !rows.is_empty() && {
                    let pairs: Vec<(usize, Contact)> =
                        guarded.iter().copied().filter(|(g, c)| approaching.get(*g).copied().unwrap_or(false) && safe::approaching(obstacles, *g, c)).collect();
                    !safety::barriers(&self.robot, &frames, obstacles, cfg, &pairs).is_empty()
                }
        } else {
            !rows.is_empty() || contacts.iter().any(|c| c.clearance < cfg.safe_distance)
        };
        if !active {
            return Ok(info);
        }
        info.mode = Mode::Retreat;
        info.barriers = rows.len();
        let (v, c) = safe::retreat(&self.robot, &frames, cfg, &retreat_from, &self.frozen, out);
        info.v_obs = v;
        info.contact = c.or_else(|| contacts.iter().copied().min_by(|a, b| a.clearance.total_cmp(&b.clearance)));
        limit_rates(&self.robot, q, self.dt, out);
        let outcome = qp::filter_with(out, &rows, &self.rate_box(q), self.qp_solver);
        info.filtered = outcome.filtered;
        info.infeasible = outcome.infeasible || outcome.failed || unmet > 0;
        limit_rates(&self.robot, q, self.dt, out);
        self.hold_frozen(out);
        if out.iter().any(|v| !v.is_finite()) {
            out.iter_mut().for_each(|v| *v = 0.0);
            return Err(Error::Numerical("safe-mode command".into()));
        }
        Ok(info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::obstacles::Sphere;

    fn robot() -> Robot {
        Robot::uniform(3, 0.1, 0.01, 0.012).unwrap()
    }

    #[test]
    fn bad_gains_are_rejected_by_the_constructor() {
        let cfg = NavigatorConfig { gain: -1.0, ..Default::default() };
        let e = Navigator::new(robot(), cfg, Vector3::new(0.0, 0.0, 0.25), 0.01).unwrap_err();
        assert!(e.to_string().starts_with("gain: expected"), "{e}");
        let e = Navigator::new(robot(), NavigatorConfig::default(), Vector3::new(f64::NAN, 0.0, 0.25), 0.01).unwrap_err();
        assert!(e.to_string().starts_with("goal: expected"), "{e}");
    }

    #[test]
    fn free_space_command_moves_the_tip_toward_the_goal() {
        let r = robot();
        let goal = Vector3::new(0.05, 0.0, 0.26);
        let mut nav = Navigator::new(r.clone(), NavigatorConfig::default(), goal, 0.01).unwrap();
        let q = vec![0.0; 9];
        let mut u = vec![0.0; 9];
        let info = nav.command(&q, &Obstacles::default(), &mut u).unwrap();
        assert!(info.contact.is_none() && !info.filtered);
        let mut q1 = q.clone();
        q1.iter_mut().zip(&u).for_each(|(q, u)| *q += 0.01 * u);
        let before = (r.pose(&q, 3.0).unwrap().p - goal).norm();
        let after = (r.pose(&q1, 3.0).unwrap().p - goal).norm();
        assert!(after < before, "{after} >= {before}");
        for (v, s) in u.iter().zip(r.segments().iter().flat_map(|s| [s.rate_max; 3])) {
            assert!(v.abs() <= s + 1e-15);
        }
    }

    #[test]
    fn both_methods_push_the_body_away_from_a_close_sphere() {
        let r = robot();
        let q = vec![0.0; 9];
        // Goal straight above: attraction alone does not move the body sideways.
        let goal = r.pose(&q, 3.0).unwrap().p;
        let sphere = Sphere::new(Vector3::new(0.03, 0.0, 0.15), 0.01);
        let obs = Obstacles { spheres: vec![sphere], points: Default::default() };
        for method in [Method::Electric, Method::Magnetic] {
            let cfg = NavigatorConfig { method, ..Default::default() };
            let mut nav = Navigator::new(r.clone(), cfg, goal, 0.01).unwrap();
            let mut u = vec![0.0; 9];
            let info = nav.command(&q, &obs, &mut u).unwrap();
            let c = info.contact.expect("a contributing pair");
            let mut q1 = q.clone();
            q1.iter_mut().zip(&u).for_each(|(q, u)| *q += 0.01 * u);
            let p0 = r.pose(&q, c.sigma).unwrap().p;
            let p1 = r.pose(&q1, c.sigma).unwrap().p;
            let d0 = (p0 - sphere.center).norm();
            let d1 = (p1 - sphere.center).norm();
            assert!(d1 > d0, "{}: {d1} <= {d0}", method.name());
        }
    }

    #[test]
    fn a_frozen_tendon_is_never_commanded_and_the_others_still_reach_for_the_goal() {
        let r = robot();
        let goal = Vector3::new(0.05, 0.0, 0.26);
        let mut nav = Navigator::new(r.clone(), NavigatorConfig::default(), goal, 0.01).unwrap();
        assert!(nav.set_frozen(&[false; 8]).unwrap_err().to_string().starts_with("frozen: expected"));
        let mut frozen = [false; 9];
        frozen[6] = true;
        nav.set_frozen(&frozen).unwrap();
        // A sphere near the body: the safety rows and the avoidance act too.
        let obs = Obstacles { spheres: vec![Sphere::new(Vector3::new(0.03, 0.0, 0.15), 0.01)], points: Default::default() };
        let mut q = vec![0.0; 9];
        let before = (r.pose(&q, 3.0).unwrap().p - goal).norm();
        let mut u = vec![0.0; 9];
        for k in 0..200 {
            // Half the run with the sphere near (avoidance and the safety rows act), half without.
            let seen = if k < 100 { obs.clone() } else { Obstacles::default() };
            nav.command(&q, &seen, &mut u).unwrap();
            assert_eq!(u[6], 0.0, "the frozen tendon was commanded: {u:?}");
            q.iter_mut().zip(&u).for_each(|(q, u)| *q += 0.01 * u);
        }
        assert_eq!(q[6], 0.0);
        let after = (r.pose(&q, 3.0).unwrap().p - goal).norm();
        assert!(after < 0.5 * before, "{after} >= {before} / 2");
        let sphere = Sphere { velocity: Vector3::new(-0.02, 0.0, 0.0), ..Sphere::new(Vector3::new(0.022, 0.0, 0.2), 0.01) };
        let close = Obstacles { spheres: vec![sphere], points: Default::default() };
        let info = nav.safe_command(&q, &close, &mut u).unwrap();
        assert_eq!(info.mode, Mode::Retreat);
        assert!(u[6] == 0.0 && u.iter().any(|v| *v != 0.0), "{u:?}");
    }

    #[test]
    fn a_command_that_runs_ahead_of_the_estimate_is_not_driven_further_and_unwinds() {
        let r = robot();
        let goal = Vector3::new(0.05, 0.0, 0.26);
        let q = vec![0.0; 9];
        let mut nav = Navigator::new(r.clone(), NavigatorConfig { windup_band: 0.0015, ..Default::default() }, goal, 0.01).unwrap();
        let mut u0 = vec![0.0; 9];
        nav.command(&q, &Obstacles::default(), &mut u0).unwrap();
        // Lags within the band (1.5 mm): the command is bit-identical.
        nav.set_command_lag(&[1e-3, -1e-3, 1.4e-3, 0.0, 0.0, 0.0, -1.4e-3, 0.0, 0.0]).unwrap();
        let mut u = vec![0.0; 9];
        nav.command(&q, &Obstacles::default(), &mut u).unwrap();
        assert_eq!(u, u0);
        // Tendon 0 commanded 5 mm ahead, tendon 4 5 mm behind: unwound at (5 - 1.5) mm / 0.5 s.
        nav.set_command_lag(&[5e-3, 0.0, 0.0, 0.0, -5e-3, 0.0, 0.0, 0.0, 0.0]).unwrap();
        nav.command(&q, &Obstacles::default(), &mut u).unwrap();
        assert!(u[0] <= -3.5e-3 / UNWIND_TIME + 1e-12, "{}", u[0]);
        assert!(u[4] >= 3.5e-3 / UNWIND_TIME - 1e-12, "{}", u[4]);
        assert!(nav.set_command_lag(&[0.0; 3]).is_err() && nav.set_command_lag(&[f64::NAN; 9]).is_err());
        // Off with windup_band = 0.
        let mut off = Navigator::new(r, NavigatorConfig { windup_band: 0.0, ..Default::default() }, goal, 0.01).unwrap();
        off.set_command_lag(&[5e-3, 0.0, 0.0, 0.0, -5e-3, 0.0, 0.0, 0.0, 0.0]).unwrap();
        off.command(&q, &Obstacles::default(), &mut u).unwrap();
        assert_eq!(u, u0);
    }

    #[test]
    fn no_tendon_is_commanded_slacker_than_the_band_and_an_excess_unwinds() {
        let r = robot();
        let q = vec![0.0; 9];
        // The goal (toward -x) lengthens tendon 0 of every segment and shortens tendons 1 and 2.
        let goal = r.pose(&q, 3.0).unwrap().p + Vector3::new(-0.05, 0.0, 0.0);
        let cfg = NavigatorConfig { slack_band: Some(1e-3), ..Default::default() };
        let mut nav = Navigator::new(r.clone(), cfg, goal, 0.01).unwrap();
        let mut u0 = vec![0.0; 9];
        nav.command(&q, &Obstacles::default(), &mut u0).unwrap();
        assert!(u0[0] > 0.0 && u0[3] > 0.0, "the test goal should lengthen tendon 0: {u0:?}");
        // No lag known: the rows are absent and the command is that of slack_band = 0.
        let mut off = Navigator::new(r.clone(), NavigatorConfig::default(), goal, 0.01).unwrap();
        let mut u_off = vec![0.0; 9];
        off.command(&q, &Obstacles::default(), &mut u_off).unwrap();
        assert_eq!(u0, u_off);
        // Tendon 0 of segment 0 is 0.9 mm slack: its commanded length may grow by 0.1 mm this
        // tick; tendon 0 of segment 1 (through segments 0 and 1) is 3 mm slack: it unwinds.
        let mut lag = vec![0.0; 9];
        lag[0] = 0.9e-3;
        lag[3] = 2.1e-3;
        nav.set_command_lag(&lag).unwrap();
        let mut u = vec![0.0; 9];
        nav.command(&q, &Obstacles::default(), &mut u).unwrap();
        assert!(0.9e-3 + 0.01 * u[0] <= 1e-3 + 1e-12, "{}", u[0]);
        assert!(u[0] + u[3] <= -(3e-3 - 1e-3) / UNWIND_TIME + 1e-9, "{} {}", u[0], u[3]);
        assert!(u[0] + u[3] + u[6] <= -(3e-3 - 1e-3) / UNWIND_TIME + 1e-9, "{u:?}");
        // Off (0): the lag changes nothing.
        off.set_command_lag(&lag).unwrap();
        off.command(&q, &Obstacles::default(), &mut u_off).unwrap();
        assert_eq!(u_off, u0);
        assert!(Navigator::new(r, NavigatorConfig { slack_band: Some(-1.0), ..Default::default() }, goal, 0.01)
            .unwrap_err()
            .to_string()
            .starts_with("slack_band: expected"));
    }

    #[test]
    fn a_measured_approach_beyond_the_command_is_held_back_and_a_measured_retreat_changes_nothing() {
        let r = robot();
        let q = vec![0.0; 9];
        let sphere = Sphere::new(Vector3::new(0.03, 0.0, 0.15), 0.01);
        let obs = Obstacles { spheres: vec![sphere], points: Default::default() };
        let goal = Vector3::new(0.04, 0.0, 0.27);
        let mut nav = Navigator::new(r.clone(), NavigatorConfig::default(), goal, 0.01).unwrap();
        let mut u0 = vec![0.0; 9];
        nav.command(&q, &obs, &mut u0).unwrap();
        // The rod bends toward +x (the sphere) by itself: tendon 0 of the first two segments
        // shortens beyond the command.
        let d = [-0.01, 0.005, 0.005, -0.01, 0.005, 0.005, 0.0, 0.0, 0.0];
        let clearance_after = |u: &[f64], d: &[f64]| {
            let q1: Vec<f64> = q.iter().zip(u).zip(d).map(|((q, u), d)| q + 0.05 * (u + d)).collect();
            let f = r.frames(&q1, true);
            closest_contacts(&r, &f, &obs, &r.backbone_sigmas(10), true)[0].clearance
        };
        nav.set_rate_mismatch(&d).unwrap();
        let mut u1 = vec![0.0; 9];
        nav.command(&q, &obs, &mut u1).unwrap();
        assert!(clearance_after(&u1, &d) > clearance_after(&u0, &d) + 1e-5, "{} vs {}", clearance_after(&u1, &d), clearance_after(&u0, &d));
        // Measured moving away: the rows are not loosened.
        let away: Vec<f64> = d.iter().map(|v| -v).collect();
        nav.set_rate_mismatch(&away).unwrap();
        nav.command(&q, &obs, &mut u1).unwrap();
        assert_eq!(u1, u0);
        nav.set_rate_mismatch(&[]).unwrap();
        nav.command(&q, &obs, &mut u1).unwrap();
        assert_eq!(u1, u0);
    }
}
