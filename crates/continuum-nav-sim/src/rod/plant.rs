//! The quasi-static Cosserat plant (`[plant] model = "cosserat-static"`): each tick the
//! commanded tendon deviations integrate the rates, `q_cmd += dt u` (clamped to the limits), and
//! the rod takes the equilibrium under the tensions of the tendon-length controller
//! (`tau_k = clip(pretension + tension_gain (l_k - l_cmd_k), 0, max_tension)`, the law of the
//! PyElastica plant's controller, `l_k` the tendon's path length on the rod and `l_cmd_k` its
//! constant-curvature length of `q_cmd`), solved together with the shape (the tensions are
//! unknowns of the shooting, so tension and shape agree to the solver's tolerance).

use std::collections::BTreeMap;
use std::time::Instant;

use nalgebra::Vector3;

use continuum_nav_core::{Error, Result, Robot};

use super::model::{Integration, Material, Node, RodModel, GRAVITY};
use super::solve::{Shooting, SolveStats, TendonUnknowns, TensionLaw};
use crate::body::{SampledBody, TrueBody};
use crate::plant::{Plant, PlantModel, PlantSpec};

/// Settings of the plant beyond the `[plant]` table (Rust API).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RodSettings {
    /// Tension of every tendon at zero length error \[N\] (0: the PyElastica plant's law; > 0:
    /// antagonistic pairs stay taut).
    pub pretension: f64,
    /// Convergence of the shooting: largest residual \[N\] (1e-6 N: below a micrometre at the
    /// tip of the chapter's robot, 2e-11 m of tendon length at 5e4 N/m).
    pub tol: f64,
}

impl Default for RodSettings {
    fn default() -> Self {
        RodSettings { pretension: 0.0, tol: 1e-6 }
    }
}

/// Commanded path length of every tendon (3N) \[m\]: tendon j of segment i runs through segments
/// 0..=i at offset `d_i`; through segment m its constant-curvature length is
/// `s_m - (d_i/d_m)(s_m - L_m - q_mj)`, `s_m = L_m + mean_j q_mj` (the PyElastica controller's).
pub fn commanded_lengths(robot: &Robot, q: &[f64]) -> Vec<f64> {
    let segs = robot.segments();
    let mut out = Vec::with_capacity(3 * segs.len());
    for (i, si) in segs.iter().enumerate() {
        for j in 0..3 {
            let mut total = 0.0;
            for (m, sm) in segs.iter().enumerate().take(i + 1) {
                let s = sm.length + (q[3 * m] + q[3 * m + 1] + q[3 * m + 2]) / 3.0;
                total += s - si.tendon_offset / sm.tendon_offset * (s - sm.length - q[3 * m + j]);
            }
            out.push(total);
        }
    }
    out
}

/// Point at fraction `t` of a step of length `h` between nodes `a` and `b`
/// (cubic Hermite: exact to the RK4 order along a smooth segment).
fn hermite(a: &Node, b: &Node, h: f64, t: f64) -> Vector3<f64> {
    let (t2, t3) = (t * t, t * t * t);
    a.p * (2.0 * t3 - 3.0 * t2 + 1.0) + a.dp * (h * (t3 - 2.0 * t2 + t)) + b.p * (3.0 * t2 - 2.0 * t3) + b.dp * (h * (t3 - t2))
}

/// The quasi-static Cosserat-rod plant.
#[derive(Debug, Clone)]
pub struct CosseratStaticPlant {
    model: RodModel,
    solver: Shooting,
    settings: RodSettings,
    gain: f64,
    max_tension: f64,
    q_cmd: Vec<f64>,
    q: Vec<f64>,
    tensions: Vec<f64>,
    integration: Integration,
    sigmas: Vec<f64>,
    ticks: usize,
    solve_s: f64,
    tension_peak: f64,
}

impl CosseratStaticPlant {
    /// The plant of `robot` with the `[plant]` table `spec` (E, nu, density, rod radius,
    /// gravity along -z, `elements_per_segment` RK4 steps per segment, tension gain and limit),
    /// at its equilibrium under the commands `q0` (3N) \[m\].
    pub fn new(robot: &Robot, spec: &PlantSpec, q0: &[f64]) -> Result<Self> {
        Self::with_settings(robot, spec, RodSettings::default(), q0)
    }

    /// As [`CosseratStaticPlant::new`] with `settings`.
    pub fn with_settings(robot: &Robot, spec: &PlantSpec, settings: RodSettings, q0: &[f64]) -> Result<Self> {
        spec.validate()?;
        robot.check_q("initial.q", q0)?;
        if !(spec.tension_gain.is_finite() && spec.tension_gain > 0.0) {
            return Err(Error::InvalidArgument {
                name: "plant.tension_gain".into(),
                expected: "a positive gain [N/m] (the cosserat-static plant moves only through its tendons)".into(),
                got: spec.tension_gain.to_string(),
            });
        }
        if !(settings.pretension.is_finite() && settings.pretension >= 0.0 && settings.pretension < spec.max_tension) {
            return Err(Error::InvalidArgument {
                name: "pretension".into(),
                expected: format!("a tension in [0, plant.max_tension = {}) [N]", spec.max_tension),
                got: settings.pretension.to_string(),
            });
        }
        if !(settings.tol.is_finite() && settings.tol > 0.0) {
            return Err(Error::InvalidArgument { name: "tol".into(), expected: "a positive residual [N]".into(), got: settings.tol.to_string() });
        }
        let material = Material {
            youngs_modulus: spec.youngs_modulus,
            poisson_ratio: spec.poisson_ratio,
            density: spec.density,
            rod_radius: spec.rod_radius,
            gravity: if spec.gravity { Vector3::new(0.0, 0.0, -GRAVITY) } else { Vector3::zeros() },
        };
        let model = RodModel::new(robot, &material, spec.elements_per_segment)?;
        let mut solver = Shooting::new(&model, settings.pretension);
        solver.tol = settings.tol;
        let n3 = robot.n_tendons();
        let mut q_cmd = q0.to_vec();
        robot.clamp_to_limits(&mut q_cmd);
        let sigmas = robot.backbone_sigmas(20);
        // Ramp from the straight rod to q0: a cold start far from the solution is where
        // shooting fails, small steps from a converged neighbour are where it does not.
        let zero = vec![0.0; n3];
        let nominal = commanded_lengths(robot, &zero);
        let law = TensionLaw::Controller { commanded: &nominal, gain: spec.tension_gain, pretension: settings.pretension, max: spec.max_tension };
        let eq = solver.solve(&model, law)?;
        let mut plant = CosseratStaticPlant {
            model,
            solver,
            settings,
            gain: spec.tension_gain,
            max_tension: spec.max_tension,
            q_cmd: zero,
            q: vec![0.0; n3],
            tensions: eq.tensions,
            integration: eq.integration,
            sigmas,
            ticks: 0,
            solve_s: 0.0,
            tension_peak: 0.0,
        };
        plant.update_q(robot);
        plant.command(robot, &q_cmd)?;
        plant.solver.stats = SolveStats::default();
        Ok(plant)
    }

    fn law<'a>(&self, commanded: &'a [f64]) -> TensionLaw<'a> {
        TensionLaw::Controller { commanded, gain: self.gain, pretension: self.settings.pretension, max: self.max_tension }
    }

    fn update_q(&mut self, robot: &Robot) {
        let nt = robot.n_tendons();
        for k in 0..nt {
            let seg = k / 3;
            self.q[k] = self.integration.lengths[seg * nt + k] - robot.segments()[seg].length;
        }
    }

    /// Sets the commanded tendon deviations (3N) \[m\] (clamped to the tendon limits) and moves
    /// the rod to their equilibrium: warm-started with the tensions as the shooting's unknowns;
    /// on failure with the unclipped tensions ([`TendonUnknowns::Unclipped`]: the tensions'
    /// form stalls where a command slackens a taut tendon at the current shape that the relaxing
    /// rod keeps taut) and a fresh Jacobian, in one step and then halving the command step (up to
    /// 64 sub-steps); then halving with the tensions. A command beyond the rod's reach is no
    /// error: the law slackens a tendon commanded beyond slack (zero tension, its length then
    /// follows the rod) and holds one commanded beyond the largest tension at it; an error is the
    /// solver's failure to find the equilibrium, and then the plant keeps its state.
    pub fn command(&mut self, robot: &Robot, q_cmd: &[f64]) -> Result<()> {
        robot.check_q("plant.q_cmd", q_cmd)?;
        let mut target = q_cmd.to_vec();
        robot.clamp_to_limits(&mut target);
        let from = self.q_cmd.clone();
        let backup = self.solver.clone();
        let mut last = None;
        let attempts = std::iter::once((TendonUnknowns::Tensions, 0))
            .chain((0..7).map(|depth| (TendonUnknowns::Unclipped, depth)))
            .chain((1..7).map(|depth| (TendonUnknowns::Tensions, depth)));
        for (form, depth) in attempts {
            let pieces = 1usize << depth;
            self.solver = backup.clone();
            if depth > 0 || form != TendonUnknowns::Tensions {
                self.solver.reset_jacobian();
            }
            let mut ok = true;
            for p in 1..=pieces {
                let f = p as f64 / pieces as f64;
                let q: Vec<f64> = from.iter().zip(&target).map(|(a, b)| a + f * (b - a)).collect();
                let cmd = commanded_lengths(robot, &q);
                match self.solver.solve_with(&self.model, self.law(&cmd), form) {
                    Ok(eq) => {
                        if p == pieces {
                            self.tensions = eq.tensions;
                            self.integration = eq.integration;
                        }
                    }
                    Err(e) => {
                        last = Some(e);
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                self.q_cmd = target;
                self.update_q(robot);
                self.tension_peak = self.tensions.iter().fold(self.tension_peak, |a, &b| a.max(b));
                return Ok(());
            }
        }
        self.solver = backup;
        Err(last.unwrap_or_else(|| Error::Numerical("plant: the rod's shooting failed".into())))
    }

    /// Commanded tendon deviations (3N) \[m\].
    pub fn commanded(&self) -> &[f64] {
        &self.q_cmd
    }

    /// Tendon tensions (3N) \[N\] of the current equilibrium.
    pub fn tensions(&self) -> &[f64] {
        &self.tensions
    }

    /// The rod model.
    pub fn model(&self) -> &RodModel {
        &self.model
    }

    /// The integration of the current equilibrium (nodes, tendon path lengths, tip state).
    pub fn integration(&self) -> &Integration {
        &self.integration
    }

    /// The shooting solver (its unknowns: the solution's base wrench and tensions).
    pub fn solver(&self) -> &Shooting {
        &self.solver
    }

    /// The solver's counters since construction.
    pub fn stats(&self) -> SolveStats {
        self.solver.stats
    }

    /// Centreline point \[m\] at body coordinate `sigma` in \[0, N\] (cubic Hermite between the
    /// RK4 nodes).
    pub fn point(&self, sigma: f64) -> Vector3<f64> {
        let n = self.model.n_segments();
        let s = self.model.steps();
        let sigma = sigma.clamp(0.0, n as f64);
        let seg = (sigma.floor() as usize).min(n - 1);
        let pos = (sigma - seg as f64) * s as f64;
        let a = (pos.floor() as usize).min(s - 1);
        let nodes = &self.integration.nodes[seg];
        hermite(&nodes[a], &nodes[a + 1], self.model.length(seg) / s as f64, pos - a as f64)
    }

    /// End of every segment \[m\].
    pub fn tips(&self) -> Vec<Vector3<f64>> {
        self.integration.nodes.iter().map(|n| n[n.len() - 1].p).collect()
    }
}

impl Plant for CosseratStaticPlant {
    fn name(&self) -> &str {
        PlantModel::CosseratStatic.name()
    }

    fn q(&self) -> &[f64] {
        &self.q
    }

    fn body(&mut self, robot: &Robot) -> Result<TrueBody> {
        let points = self.sigmas.iter().map(|&s| self.point(s)).collect();
        Ok(TrueBody::Sampled(SampledBody::new(robot, self.sigmas.clone(), points, self.tips())?))
    }

    fn advance(&mut self, robot: &Robot, u: &[f64], dt: f64) -> Result<()> {
        if u.len() != self.q_cmd.len() || !u.iter().all(|v| v.is_finite()) || !(dt.is_finite() && dt >= 0.0) {
            return Err(Error::InvalidArgument {
                name: "u".into(),
                expected: format!("{} finite tendon rates [m/s] and a non-negative dt", self.q_cmd.len()),
                got: format!("{} values, dt = {dt}", u.len()),
            });
        }
        let t0 = Instant::now();
        let mut q: Vec<f64> = self.q_cmd.iter().zip(u).map(|(q, u)| q + dt * u).collect();
        robot.clamp_to_limits(&mut q);
        self.command(robot, &q)?;
        self.solve_s += t0.elapsed().as_secs_f64();
        self.ticks += 1;
        Ok(())
    }

    fn metrics(&mut self) -> Result<BTreeMap<String, f64>> {
        let ticks = self.ticks.max(1) as f64;
        let st = self.solver.stats;
        Ok(BTreeMap::from([
            ("plant_us_per_tick".to_string(), 1e6 * self.solve_s / ticks),
            ("max_tension".to_string(), self.tension_peak),
            ("rod_iterations_per_tick".to_string(), st.iterations as f64 / ticks),
            ("rod_integrations_per_tick".to_string(), st.integrations as f64 / ticks),
            ("rod_jacobians".to_string(), st.jacobians as f64),
        ]))
    }
}
