//! The quasi-static Cosserat plant (`cosserat-static`, crate::rod) against closed forms: a pure
//! tip moment gives an exact arc, a light cantilever sags as Euler-Bernoulli (plus Timoshenko
//! shear), straight tendons without gravity give the constant-curvature arcs of the tendon
//! lengths measured on the rod, those lengths are the lengths of the tendon paths, the tension
//! law holds on the solved shape, a warm tick takes few steps, a tick that slackens taut tendons
//! reaches the equilibrium of a cold ramp, the two forms of the tendon unknowns agree, and the
//! plant runs in a Session.

use nalgebra::Vector3;

use continuum_nav_core::Robot;
use continuum_nav_sim::rod::{commanded_lengths, CosseratStaticPlant, Material, RodModel, Shooting, TendonUnknowns, TensionLaw, KINK_BAND};
use continuum_nav_sim::{Plant, PlantModel, PlantSpec, RunOptions, Scenario, Session};

fn material(e: f64, gravity: Vector3<f64>) -> Material {
    Material { youngs_modulus: e, poisson_ratio: 0.5, density: 1100.0, rod_radius: 0.0, gravity }
}

fn solve(model: &RodModel, tau: &[f64]) -> continuum_nav_sim::rod::Equilibrium {
    let mut s = Shooting::new(model, 0.0);
    s.solve(model, TensionLaw::Fixed(tau)).unwrap()
}

#[test]
fn a_pure_tip_moment_bends_a_segment_into_an_exact_arc() {
    let robot = Robot::uniform(1, 0.1, 0.01, 0.012).unwrap();
    let mut worst = Vec::new();
    for steps in [10, 40] {
        let mut model = RodModel::new(&robot, &material(2e6, Vector3::zeros()), steps).unwrap();
        let kappa = 10.0; // 1 rad over the segment
        model.tip_moment = Vector3::new(0.0, kappa * model.bending_stiffness(0), 0.0);
        let eq = solve(&model, &[0.0; 3]);
        let h = 0.1 / steps as f64;
        let mut err: f64 = 0.0;
        for (k, node) in eq.integration.nodes[0].iter().enumerate() {
            let s = k as f64 * h;
            let arc = Vector3::new((1.0 - (kappa * s).cos()) / kappa, 0.0, (kappa * s).sin() / kappa);
            err = err.max((node.p - arc).norm());
        }
        worst.push(err);
    }
    eprintln!("tip moment arc: largest node error {:.3e} m at 10 steps, {:.3e} m at 40", worst[0], worst[1]);
    // RK4: 0.1 rad per step at 10 steps, error of order (kappa h)^4 of the segment.
    assert!(worst[0] < 1e-7, "10 steps: {:e} m", worst[0]);
    assert!(worst[1] < worst[0] / 100.0, "40 steps: {:e} m vs {:e} m", worst[1], worst[0]);
}

#[test]
fn a_light_cantilever_sags_as_euler_bernoulli_with_timoshenko_shear() {
    let robot = Robot::uniform(1, 0.1, 0.003, 0.005).unwrap();
    let g = Vector3::new(-9.80665, 0.0, 0.0);
    let model = RodModel::new(&robot, &material(1e8, g), 20).unwrap();
    let eq = solve(&model, &[0.0; 3]);
    let sag = -eq.integration.tip.p.x;
    let (r, l, e) = (0.005_f64, 0.1_f64, 1e8);
    let area = std::f64::consts::PI * r * r;
    let w = 1100.0 * 9.80665 * area;
    let eb = w * l.powi(4) / (8.0 * e * 0.25 * area * r * r);
    let shear = w * l * l / (2.0 * e / 3.0 * area); // G = E / 3 at nu = 0.5, no shear factor
    let rel = (sag - eb - shear).abs() / eb;
    eprintln!("cantilever: sag {sag:.6e} m, Euler-Bernoulli {eb:.6e} m, + shear {:.6e} m, rel {rel:.3e}", eb + shear);
    assert!(rel < 2e-4, "sag {sag:e} m, Euler-Bernoulli {eb:e} m + shear {shear:e} m: rel {rel:e}");
    assert!(((sag - eb) / eb) < 0.01, "shear is small: {}", (sag - eb) / eb);
}

/// Largest distance \[m\] between the plant's body and the constant-curvature body of its
/// measured q, over 20 samples per segment.
fn cc_gap(robot: &Robot, plant: &mut CosseratStaticPlant) -> f64 {
    let q = plant.q().to_vec();
    let frames = robot.frames(&q, false);
    robot.backbone_sigmas(20).iter().map(|&s| (plant.point(s) - robot.position_at(&frames, s)).norm()).fold(0.0, f64::max)
}

#[test]
fn straight_tendons_without_gravity_give_the_constant_curvature_arcs_of_the_measured_q() {
    let robot = Robot::default_robot();
    let model = RodModel::new(&robot, &material(2e6, Vector3::zeros()), 10).unwrap();
    // One tendon of the last segment (runs the whole rod): one arc.
    let mut tau = [0.0; 9];
    tau[6] = 2.0;
    let (err, q) = arc_gap(&robot, &solve(&model, &tau));
    eprintln!("one tendon, 3 segments: largest node distance to the arc of the measured q {err:.3e} m");
    assert!(err < 1e-9, "one tendon: {err:e} m");
    // Its curvature per unit length of the compressed rod: tau d / (E I (1 - tau/EA)).
    let cfg = robot.config(&q).unwrap();
    let ei = model.bending_stiffness(0);
    let expected = 2.0 * 0.01 / (ei * (1.0 - 2.0 / model.axial_stiffness(0)));
    assert!((cfg[0].kappa - expected).abs() / expected < 1e-9, "kappa {} vs {expected}", cfg[0].kappa);
    // Tendons of every segment at different angles: an arc per segment.
    let (err, _) = arc_gap(&robot, &solve(&model, &[2.0, 0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, 1.0]));
    eprintln!("three tendons on three segments: largest node distance to the arcs of the measured q {err:.3e} m");
    assert!(err < 1e-9, "three segments: {err:e} m");
}

/// Largest distance \[m\] of the RK4 nodes of `eq` (10 steps per segment of 0.1 m) from the
/// constant-curvature body of the tendon deviations measured on it, and those deviations.
fn arc_gap(robot: &Robot, eq: &continuum_nav_sim::rod::Equilibrium) -> (f64, Vec<f64>) {
    let nt = robot.n_tendons();
    let q: Vec<f64> = (0..nt).map(|k| eq.integration.lengths[(k / 3) * nt + k] - 0.1).collect();
    let frames = robot.frames(&q, false);
    let mut err: f64 = 0.0;
    for (seg, nodes) in eq.integration.nodes.iter().enumerate() {
        for (k, n) in nodes.iter().enumerate() {
            let s = seg as f64 + k as f64 / (nodes.len() - 1) as f64;
            err = err.max((n.p - robot.position_at(&frames, s)).norm());
        }
    }
    (err, q)
}

fn spec(gravity: bool) -> PlantSpec {
    PlantSpec { model: PlantModel::CosseratStatic, gravity, ..PlantSpec::default() }
}

#[test]
fn the_plant_without_gravity_is_the_constant_curvature_body_of_its_measured_q_under_the_tension_law() {
    let robot = Robot::default_robot();
    let q0 = [-0.004, 0.002, 0.002, 0.001, -0.002, 0.001, 0.0, 0.001, -0.001];
    let mut plant = CosseratStaticPlant::new(&robot, &spec(false), &q0).unwrap();
    let gap = cc_gap(&robot, &mut plant);
    eprintln!("plant, gravity off: body (20 samples per segment) to the arcs of its measured q {gap:.3e} m");
    // The Hermite samples between RK4 nodes carry the interpolation error (~1e-8 m).
    assert!(gap < 1e-7, "{gap:e} m");
    // The tensions are the controller's law at the solved lengths (consistent to the tolerance).
    let sp = spec(false);
    let cmd = commanded_lengths(&robot, plant.commanded());
    let integ = plant.integration();
    for k in 0..9 {
        let l: f64 = (0..3).map(|s| integ.lengths[s * 9 + k]).sum();
        let raw = sp.tension_gain * (l - cmd[k]);
        let law = raw.clamp(0.0, sp.max_tension);
        // To the solver's tolerance (1e-6 N) off the law's corners; within a quarter of the
        // rounding band more on them.
        let bound = if raw.abs() < KINK_BAND || (raw - sp.max_tension).abs() < KINK_BAND { 0.25 * KINK_BAND + 1e-6 } else { 1e-6 };
        assert!((plant.tensions()[k] - law).abs() <= bound, "tendon {k}: {} vs {law}", plant.tensions()[k]);
    }
    assert!(plant.tensions()[0] > 1.0, "tendon 0 pulls: {:?}", plant.tensions());
}

#[test]
fn the_measured_q_are_the_lengths_of_the_tendon_paths() {
    let robot = Robot::default_robot();
    let q0 = [-0.006, 0.003, 0.003, 0.002, -0.004, 0.002, 0.0, 0.002, -0.002];
    let plant = CosseratStaticPlant::new(&robot, &spec(true), &q0).unwrap();
    // A fine integration of the same solution: the tendon paths p + R r_k as polylines.
    let fine_steps = 1000;
    let sp = spec(true);
    let material = Material {
        youngs_modulus: sp.youngs_modulus,
        poisson_ratio: sp.poisson_ratio,
        density: sp.density,
        rod_radius: sp.rod_radius,
        gravity: Vector3::new(0.0, 0.0, -9.80665),
    };
    let fine = RodModel::new(&robot, &material, fine_steps).unwrap();
    let x = plant.solver().unknowns();
    let integ = fine
        .integrate(Vector3::new(x[0], x[1], x[2]), Vector3::new(x[3], x[4], x[5]) * 0.3, &x[6..], &nalgebra::Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0), true)
        .unwrap();
    let mut worst: f64 = 0.0;
    for k in 0..9 {
        let seg = k / 3;
        let t = continuum_nav_core::kinematics::TENDON_ANGLES[k % 3];
        let r = Vector3::new(0.01 * t.cos(), 0.01 * t.sin(), 0.0);
        let path: Vec<Vector3<f64>> = integ.nodes[seg].iter().map(|n| n.p + n.r * r).collect();
        let len: f64 = path.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
        worst = worst.max((len - 0.1 - plant.q()[k]).abs());
    }
    eprintln!("measured q against the tendon polylines of a 1000-step integration: {worst:.3e} m");
    // RK4 at 10 steps per segment against the chords of 1000.
    // The chords of 1000 steps fall short of the arcs by ~kappa^2 h^2 L / 24 ~ 2e-9 m.
    assert!(worst < 3e-9, "{worst:e} m");
}

#[test]
fn warm_ticks_take_at_most_three_steps_but_for_a_few_and_the_body_follows_the_commands() {
    let robot = Robot::default_robot();
    let mut plant = CosseratStaticPlant::new(&robot, &spec(true), &[0.0; 9]).unwrap();
    let u = [-0.02, 0.01, 0.01, 0.0, -0.01, 0.01, 0.01, 0.0, -0.01];
    let mut steps = Vec::new();
    for _ in 0..100 {
        let before = plant.stats().iterations;
        plant.advance(&robot, &u, 0.01).unwrap();
        steps.push(plant.stats().iterations - before);
    }
    let within = steps.iter().filter(|&&s| s <= 3).count();
    let worst = *steps.iter().max().unwrap();
    eprintln!("warm ticks: {within}/100 within 3 LM steps, worst {worst}; {:?}", plant.stats());
    // Measured: 98/100, worst 5 (the ticks where a tendon goes taut or slack, or the command
    // hits its limit, take longer).
    assert!(within >= 95, "{within}/100 ticks within 3 steps: {steps:?}");
    assert!(worst <= 8, "{worst} steps in a tick");
    // 20 mm of tendon 0 commanded: segment 0 bends toward +x.
    let body = plant.body(&robot).unwrap();
    assert!(body.tips(&robot)[0].x > 0.01, "{:?}", body.tips(&robot)[0]);
    assert!(plant.q()[0] < -0.01, "{:?}", plant.q());
}

#[test]
fn a_session_runs_on_the_cosserat_static_plant_and_names_bad_keys() {
    let toml = "duration = 0.3\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n[plant]\nmodel = \"cosserat-static\"\n";
    let sc = Scenario::from_toml(toml).unwrap();
    let r = Session::new(&sc, RunOptions::default()).unwrap().run().unwrap();
    assert_eq!(r.metrics.ticks, 31);
    assert_eq!(r.metrics.plant, "cosserat-static");
    assert!(r.metrics.plant_metrics["plant_us_per_tick"] > 0.0);
    assert!(r.arrays.q_true.iter().all(|v| v.is_finite()));
    let bad = Scenario::from_toml(&format!("{toml}tension_gain = 0.0\n")).unwrap();
    let e = Session::new(&bad, RunOptions::default()).err().expect("a zero gain is refused").to_string();
    assert!(e.contains("plant.tension_gain"), "{e}");
    let bad = Scenario::from_toml(&format!("{toml}youngs_modulus = -1.0\n"));
    assert!(bad.is_err_and(|e| e.to_string().contains("plant.youngs_modulus")));
}

/// Ticks 103-105 of `static-clutter-0-0026` (seed 0, as shipped) on this plant: at 105 the
/// commands (2e-4 m per tendon and tick, 10 N of the law at 5e4 N/m) slacken tendons 1, 4 and 7
/// at the shape of 104 already at 1/64 of the step, while the relaxed rod keeps 1 and 4 taut.
const SLACKENING_TICKS: [[f64; 9]; 3] = [
    [
        -0.000657453275892697,
        -0.0003984674501341037,
        0.0009985193640086143,
        -0.00024412257968790138,
        -0.0003056343746607674,
        0.0005156359300263305,
        -8.416694166624928e-5,
        -0.00010671508205887606,
        0.00015720871737440995,
    ],
    [
        -0.0006645237619390197,
        -0.00040164840332491524,
        0.0010270750288381106,
        -0.00024192541951006933,
        -0.0003053427497385425,
        0.0005322263372830351,
        -7.923196384140366e-5,
        -0.00010204181354585816,
        0.0001666934911397132,
    ],
    [
        -0.0008645237265361633,
        -0.00020164840349264649,
        0.0010270750288381106,
        -0.00025663876136271474,
        -0.0001053427499461064,
        0.0003322263374801978,
        -0.0002145178495926748,
        9.795817582305356e-5,
        -3.3306507839482444e-5,
    ],
];

#[test]
fn a_command_that_slackens_taut_tendons_at_the_current_shape_reaches_the_equilibrium_of_a_cold_ramp() {
    let robot = Robot::default_robot();
    let [q103, q104, q105] = SLACKENING_TICKS;
    let mut plant = CosseratStaticPlant::new(&robot, &spec(true), &q103).unwrap();
    plant.command(&robot, &q104).unwrap();
    // With the tensions as the only unknowns every try of this tick (warm, fresh Jacobian, 2-64
    // pieces) stalled and the plant returned an error.
    plant.command(&robot, &q105).unwrap();
    let tau = plant.tensions().to_vec();
    // The same command reached by the ramp from the straight rod.
    let cold = CosseratStaticPlant::new(&robot, &spec(true), &q105).unwrap();
    let gap = plant.tips().iter().zip(cold.tips()).map(|(a, b)| (a - b).norm()).fold(0.0, f64::max);
    let dtau = tau.iter().zip(cold.tensions()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!("tick 105: tensions {tau:.4?}; against the cold ramp: tips {gap:.1e} m, tensions {dtau:.1e} N");
    // Measured: below 1e-11 m and 1e-9 N (both solves to 1e-6 N of residual).
    assert!(gap < 1e-9, "{gap:e} m");
    assert!(dtau < 1e-6, "{dtau:e} N");
    // Tendons 3 and 7 go slack at zero tension, 1 and 4 stay taut.
    assert!(tau.iter().all(|t| t.is_finite() && *t >= 0.0), "{tau:?}");
    assert!(tau[3] < 1e-9 && tau[7] < 1e-9, "{tau:?}");
    assert!(tau[1] > 0.1 && tau[4] > 0.1, "{tau:?}");
}

#[test]
fn the_unclipped_unknowns_solve_the_same_equilibria_as_the_tensions() {
    let robot = Robot::default_robot();
    let sp = spec(true);
    let mut plant = CosseratStaticPlant::new(&robot, &sp, &[0.0; 9]).unwrap();
    let u = [-0.02, 0.01, 0.01, 0.0, -0.01, 0.01, 0.01, 0.0, -0.01];
    let mut worst: f64 = 0.0;
    for tick in 0..30 {
        // The last tick's solution, with a fresh Jacobian: a solve of one tick's change.
        let mut s = plant.solver().clone();
        s.reset_jacobian();
        plant.advance(&robot, &u, 0.01).unwrap();
        if tick % 10 != 9 {
            continue;
        }
        let cmd = commanded_lengths(&robot, plant.commanded());
        let law = TensionLaw::Controller { commanded: &cmd, gain: sp.tension_gain, pretension: 0.0, max: sp.max_tension };
        let eq = s.solve_with(plant.model(), law, TendonUnknowns::Unclipped).unwrap();
        assert!(eq.iterations >= 1, "tick {tick}: a solve from the last tick");
        let gap = eq.integration.tip.p - plant.integration().tip.p;
        let dtau = eq.tensions.iter().zip(plant.tensions()).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        worst = worst.max(gap.norm());
        assert!(dtau < 1e-6, "tick {tick}: {dtau:e} N");
    }
    eprintln!("unclipped against tension unknowns: tips within {worst:.1e} m");
    assert!(worst < 1e-9, "{worst:e} m");
}
