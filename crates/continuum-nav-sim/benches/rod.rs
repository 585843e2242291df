//! Criterion benchmark of the quasi-static Cosserat plant: one warm-started plant tick of the
//! 3-segment robot, and the whole closed-loop tick (plant, sensors, EKF, navigator, metrics) on
//! it beside the constant-curvature plant, in one run.

use continuum_nav_core::Robot;
use continuum_nav_sim::rod::CosseratStaticPlant;
use continuum_nav_sim::{Plant, PlantModel, PlantSpec, RunOptions, Scenario, Session};
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};

/// A 3 s run reaching past a sphere (301 ticks, restarted outside the timing when over).
const SCENARIO: &str = "duration = 3.0\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n[[obstacles]]\ncenter = [0.05, 0.0, 0.15]\nradius = 0.02\n";

fn plant_tick(c: &mut Criterion) {
    let robot = Robot::default_robot();
    let spec = PlantSpec { model: PlantModel::CosseratStatic, ..PlantSpec::default() };
    let mut plant = CosseratStaticPlant::new(&robot, &spec, &[0.0; 9]).unwrap();
    let u = [-0.02, 0.01, 0.01, 0.01, -0.02, 0.01, 0.01, 0.01, -0.02];
    let mut k = 0usize;
    let mut g = c.benchmark_group("cosserat-static plant");
    g.sample_size(30);
    // Tendon rates that reverse every 100 ticks (0.2 s of 20 mm/s): a moving, bent rod.
    g.bench_function("one warm-started tick (3 segments, 10 RK4 steps each)", |b| {
        b.iter(|| {
            let s = if (k / 100).is_multiple_of(2) { 1.0 } else { -1.0 };
            let v: Vec<f64> = u.iter().map(|x| s * x).collect();
            k += 1;
            plant.advance(&robot, &v, 0.01).unwrap();
        })
    });
    g.finish();
}

fn session_tick(c: &mut Criterion) {
    let mut g = c.benchmark_group("closed-loop tick (magnetic)");
    g.sample_size(30);
    for model in ["constant-curvature", "cosserat-static"] {
        let sc = Scenario::from_toml(&format!("{SCENARIO}[plant]\nmodel = \"{model}\"\n")).unwrap();
        let opts = RunOptions { method: None, seed: Some(0), record: false };
        let mut session = Session::new(&sc, opts).unwrap();
        g.bench_function(model, |b| {
            b.iter_custom(|iters| {
                let mut spent = Duration::ZERO;
                for _ in 0..iters {
                    if session.done() {
                        session = Session::new(&sc, opts).unwrap();
                    }
                    let t0 = Instant::now();
                    session.step().unwrap();
                    spent += t0.elapsed();
                }
                spent
            })
        });
    }
    g.finish();
}

criterion_group!(benches, plant_tick, session_tick);
criterion_main!(benches);
