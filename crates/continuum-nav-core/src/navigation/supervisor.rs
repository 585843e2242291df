//! One control tick with its fallback, for every loop that closes on an estimator (the
//! simulator, the ROS 2 node, Python): the navigator's command on the estimate while the
//! estimator trusts it (ready, no health flag), otherwise the navigator's safe mode
//! ([`super::safe`]) on a dead-reckoned state: the last trusted estimate integrated with the
//! rates commanded since, kept within the tendon limits.

use super::{CommandInfo, MeasuredApproach, Mode, Navigator};
use crate::error::{check_positive, invalid, Result};
use crate::estimation::MultistageEkf;
use crate::obstacles::Obstacles;

/// Standard deviations of the backbone position the barrier margin allows for (docs/safety.md,
/// item 4).
pub const ESTIMATE_SIGMAS: f64 = 3.0;

/// The dead-reckoned state and the choice between navigation and safe mode.
#[derive(Debug, Clone)]
pub struct Supervisor {
    q_dr: Vec<f64>,
    dt: f64,
    trusted_once: bool,
    /// The commanded tendon deviations as the robot's tendon controllers integrate them: the
    /// first trusted estimate plus every rate sent since, clamped to the limits as they clamp
    /// (3N) \[m\]; empty before the first trusted tick.
    q_cmd: Vec<f64>,
    lag: Vec<f64>,
    /// The estimate and the command of the last tick, and the smoothed rate mismatch.
    last: Option<(Vec<f64>, Vec<f64>)>,
    mismatch: Vec<f64>,
}

/// Weight of the previous value in the smoothed rate mismatch (about 5 ticks).
const MISMATCH_SMOOTHING: f64 = 0.8;

impl Supervisor {
    /// Starts dead reckoning from `q0` (3N,) \[m\] (usually the estimator's initial state) with the
    /// control period `dt` \[s\].
    pub fn new(q0: &[f64], dt: f64) -> Result<Self> {
        check_positive("dt", dt)?;
        if let Some((i, v)) = q0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(invalid("q0", format!("finite tendon deviations [m] (index {i})"), v));
        }
        Ok(Supervisor { q_dr: q0.to_vec(), dt, trusted_once: false, q_cmd: Vec::new(), lag: Vec::new(), last: None, mismatch: Vec::new() })
    }

    /// The dead-reckoned tendon state (3N,) \[m\]: the estimate while it is trusted.
    pub fn dead_reckoned(&self) -> &[f64] {
        &self.q_dr
    }

    /// The commanded tendon deviations as integrated from the first trusted estimate (3N) \[m\];
    /// empty before it (see [`Navigator::set_command_lag`]).
    pub fn commanded(&self) -> &[f64] {
        &self.q_cmd
    }

    /// The command of this tick into `out` (3N,) \[m/s\], from the estimator's state after its
    /// step of this tick and the sensed `obstacles`; then advances the dead reckoning by the
    /// command when it was not a navigation command.
    pub fn command(&mut self, ekf: &MultistageEkf, nav: &mut Navigator, obstacles: &Obstacles, out: &mut [f64]) -> Result<CommandInfo> {
        let n3 = nav.robot().n_tendons();
        if self.q_dr.len() != n3 || ekf.state().len() != n3 || out.len() != n3 {
            return Err(invalid("ekf", format!("an estimator, navigator and supervisor of one robot ({n3} tendons)"), ekf.state().len()));
        }
        // A tendon the estimator found stuck is held fixed: planned without, never commanded.
        nav.set_frozen(ekf.stuck_tendons())?;
        let info = if ekf.trusted() {
            self.trusted_once = true;
            self.q_dr.copy_from_slice(ekf.state());
            nav.set_estimate_error(super::margin::estimate_error(nav.robot(), ekf.state(), ekf.covariance(), ESTIMATE_SIGMAS))?;
            if self.q_cmd.is_empty() {
                self.q_cmd = ekf.state().to_vec();
            }
            self.lag.clear();
            self.lag.extend(self.q_cmd.iter().zip(ekf.state()).map(|(c, e)| c - e));
            nav.set_command_lag(&self.lag)?;
            // The measured approach, once the innovations have shown that the plant is not the
            // model (estimation/health.rs scaled the process noise): on the model's own plant
            // the rows stay the commanded ones.
            let x = ekf.state();
            if let Some((x0, u0)) = &self.last {
                let d = x.iter().zip(x0).zip(u0).map(|((a, b), u)| (a - b) / self.dt - u);
                if self.mismatch.len() == n3 {
                    self.mismatch.iter_mut().zip(d).for_each(|(m, v)| *m = MISMATCH_SMOOTHING * *m + (1.0 - MISMATCH_SMOOTHING) * v);
                } else {
                    self.mismatch = d.collect();
                }
            }
            // "always" (a plant other than the model, config.rs MeasuredApproach): from the first
            // trusted tick, since the rod approaches faster than commanded long before the
            // innovations' test has settled (two windows). So also once an actuator model (lag,
            // rate cap) is identified: the plant moves by the model's rates, not the commanded ones.
            let measured = match nav.config().measured_approach {
                MeasuredApproach::Always => true,
                MeasuredApproach::Auto | MeasuredApproach::Adapted => ekf.health().adapted_ticks() > 0 || ekf.health().actuator_model().is_some(),
            };
            nav.set_rate_mismatch(if measured { &self.mismatch } else { &[] })?;
            nav.command(ekf.state(), obstacles, out)?
        } else if !self.trusted_once {
            // The start: still, but for a retreat from what is sensed to approach.
            nav.safe_command_with(&self.q_dr, obstacles, out, true)?
        } else {
            nav.safe_command(&self.q_dr, obstacles, out)?
        };
        if info.mode != Mode::Navigate {
            for (q, u) in self.q_dr.iter_mut().zip(out.iter()) {
                *q += self.dt * u;
            }
            nav.robot().clamp_to_limits(&mut self.q_dr);
        }
        self.last = ekf.trusted().then(|| (ekf.state().to_vec(), out.to_vec()));
        if !ekf.trusted() {
            self.mismatch.clear();
        }
        if !self.q_cmd.is_empty() {
            for (q, u) in self.q_cmd.iter_mut().zip(out.iter()) {
                *q += self.dt * u;
            }
            nav.robot().clamp_to_limits(&mut self.q_cmd);
        }
        Ok(info)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::EkfSettings;
    use crate::kinematics::Robot;
    use crate::obstacles::Sphere;
    use crate::NavigatorConfig;
    use nalgebra::Vector3;

    fn setup() -> (Robot, MultistageEkf, Navigator) {
        let r = Robot::default_robot();
        let ekf = MultistageEkf::new(r.clone(), EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3), &[0.0; 9]).unwrap();
        let nav = Navigator::new(r.clone(), NavigatorConfig::default(), Vector3::new(0.05, 0.0, 0.2), 0.01).unwrap();
        (r, ekf, nav)
    }

    #[test]
    fn untrusted_holds_while_nothing_is_near_and_retreats_and_reckons_when_something_is() {
        let (r, ekf, mut nav) = setup();
        assert!(!ekf.trusted()); // no reading yet
        let mut sup = Supervisor::new(ekf.state(), 0.01).unwrap();
        let mut u = [1.0; 9];
        let info = sup.command(&ekf, &mut nav, &Obstacles::default(), &mut u).unwrap();
        assert_eq!(info.mode, Mode::Hold);
        assert_eq!(u, [0.0; 9]);
        assert_eq!(sup.dead_reckoned(), &[0.0; 9]);
        // a sphere 5 mm from the middle of the straight arm: back away, and integrate the command
        let mid = r.pose(&[0.0; 9], 1.5).unwrap().p;
        let mut sphere = Sphere::new(mid + Vector3::new(r.segments()[1].radius + 0.015, 0.0, 0.0), 0.01);
        // At the start (never trusted) a still sphere, however near, is held still for.
        let info = sup.command(&ekf, &mut nav, &Obstacles { spheres: vec![sphere], ..Default::default() }, &mut u).unwrap();
        assert_eq!(info.mode, Mode::Hold);
        assert_eq!(u, [0.0; 9]);
        // So is one just seen, whose velocity is unknown (0, uncertain by the speed bound): its
        // approach is not sensed, only not yet ruled out.
        sphere.speed_uncertainty = 0.05;
        let info = sup.command(&ekf, &mut nav, &Obstacles { spheres: vec![sphere], ..Default::default() }, &mut u).unwrap();
        assert_eq!(info.mode, Mode::Hold);
        assert_eq!(u, [0.0; 9]);
        // Approaching at 20 mm/s, but no faster than its uncertainty: still held for.
        sphere.velocity = Vector3::new(-0.02, 0.0, 0.0);
        sphere.speed_uncertainty = 0.0195;
        let info = sup.command(&ekf, &mut nav, &Obstacles { spheres: vec![sphere], ..Default::default() }, &mut u).unwrap();
        assert_eq!(info.mode, Mode::Hold);
        // One sensed to approach (its closing speed beyond its uncertainty) is retreated from.
        sphere.speed_uncertainty = 0.005;
        let obs = Obstacles { spheres: vec![sphere], ..Default::default() };
        let info = sup.command(&ekf, &mut nav, &obs, &mut u).unwrap();
        assert_eq!(info.mode, Mode::Retreat);
        assert!(u.iter().any(|v| v.abs() > 0.0));
        for (q, v) in sup.dead_reckoned().iter().zip(&u) {
            assert!((q - 0.01 * v).abs() < 1e-15);
        }
    }

    #[test]
    fn the_commanded_deviations_integrate_every_rate_sent_from_the_first_trusted_estimate() {
        let (r, mut ekf, mut nav) = setup();
        let mut sup = Supervisor::new(ekf.state(), 0.01).unwrap();
        let mut u = [0.0; 9];
        sup.command(&ekf, &mut nav, &Obstacles::default(), &mut u).unwrap();
        assert!(sup.commanded().is_empty(), "anchored before the estimate was trusted");
        let tips = r.tips(&[0.0; 9]).unwrap();
        let y: Vec<f64> = tips.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let mut sent = Vec::new();
        for _ in 0..400 {
            ekf.step(&u, &y).unwrap();
            let anchored = sup.commanded().is_empty() && ekf.trusted();
            let x = ekf.state().to_vec();
            sup.command(&ekf, &mut nav, &Obstacles::default(), &mut u).unwrap();
            if anchored {
                sent.push(x);
            }
            if !sent.is_empty() {
                sent.push(u.to_vec());
            }
        }
        assert!(!sent.is_empty(), "never trusted");
        let mut q = sent[0].clone();
        for v in &sent[1..] {
            q.iter_mut().zip(v).for_each(|(q, v)| *q += 0.01 * v);
            r.clamp_to_limits(&mut q);
        }
        assert_eq!(sup.commanded(), &q[..]);
    }

    #[test]
    fn the_measured_approach_acts_from_the_first_trusted_tick_with_always_and_after_adaptation_otherwise() {
        use crate::navigation::MeasuredApproach;
        let r = Robot::default_robot();
        let tips = r.tips(&[0.0; 9]).unwrap();
        let y: Vec<f64> = tips.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let run = |mode: MeasuredApproach| {
            let mut ekf = MultistageEkf::new(r.clone(), EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3), &[0.0; 9]).unwrap();
            let cfg = NavigatorConfig { measured_approach: mode, ..Default::default() };
            let mut nav = Navigator::new(r.clone(), cfg, Vector3::new(0.05, 0.0, 0.2), 0.01).unwrap();
            let mut sup = Supervisor::new(ekf.state(), 0.01).unwrap();
            let mut u = [0.0; 9];
            let mut trusted = 0;
            while trusted < 5 {
                ekf.step(&u, &y).unwrap();
                trusted += usize::from(ekf.trusted());
                sup.command(&ekf, &mut nav, &Obstacles::default(), &mut u).unwrap();
            }
            assert_eq!(ekf.health().adapted_ticks(), 0);
            nav.rate_mismatch().len()
        };
        assert_eq!(run(MeasuredApproach::Always), 9);
        // Unresolved auto (no plant named) is adapted: nothing before the innovations' test.
        assert_eq!(run(MeasuredApproach::Adapted), 0);
        assert_eq!(run(MeasuredApproach::Auto), 0);
        assert_eq!(MeasuredApproach::Auto.resolved(true), MeasuredApproach::Adapted);
        assert_eq!(MeasuredApproach::Auto.resolved(false), MeasuredApproach::Always);
        assert!(MeasuredApproach::parse("sometimes").unwrap_err().to_string().starts_with("measured_approach:"));
    }

    #[test]
    fn bad_construction_names_the_argument() {
        assert!(Supervisor::new(&[0.0; 9], 0.0).unwrap_err().to_string().starts_with("dt:"));
        assert!(Supervisor::new(&[f64::NAN; 9], 0.01).unwrap_err().to_string().starts_with("q0:"));
        let (_, ekf, mut nav) = setup();
        let mut sup = Supervisor::new(&[0.0; 6], 0.01).unwrap();
        assert!(sup.command(&ekf, &mut nav, &Obstacles::default(), &mut [0.0; 9]).is_err());
    }
}
