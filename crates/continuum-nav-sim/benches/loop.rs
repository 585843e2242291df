//! Criterion benchmark of the whole closed-loop tick (plant, sensors, EKF, navigator, metrics),
//! recorded and metrics-only.

use continuum_nav_core::Method;
use continuum_nav_sim::{run, RunOptions, Scenario};
use criterion::{criterion_group, criterion_main, Criterion};

fn closed_loop(c: &mut Criterion) {
    let text = "duration = 1.0\n[[goals]]\nposition = [0.05, 0.0, 0.26]\n[[obstacles]]\ncenter = [0.05, 0.0, 0.15]\nradius = 0.02\n";
    let sc = Scenario::from_toml(text).unwrap();
    let mut g = c.benchmark_group("simulate 101 ticks (plant, sensors, EKF, navigator, metrics)");
    g.sample_size(20);
    for m in [Method::Guarded, Method::Electric, Method::Magnetic] {
        for record in [true, false] {
            let label = format!("{}{}", m.name(), if record { "" } else { ", metrics only" });
            let opts = RunOptions { method: Some(m), seed: Some(0), record };
            g.bench_function(label, |b| b.iter(|| run(&sc, opts).unwrap().metrics.ticks));
        }
    }
    g.finish();
}

criterion_group!(benches, closed_loop);
criterion_main!(benches);
