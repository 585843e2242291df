//! Steps a scenario file with the camera map and prints, every `EVERY` ticks (default 50), what the
//! map did and what the navigator did, and how far the map's cloud lies from the true spheres
//! (points more than a voxel diagonal outside every sphere are "phantom": the unknown-shadow bound or
//! stale cells; those close to the body stop the robot short of its goal). A probe for tuning the
//! map: `cargo run --release --example map_probe -- FILE [METHOD] [SEED] [EVERY]`.
use continuum_nav_core::Method;
use continuum_nav_sim::scenario::Scenario;
use continuum_nav_sim::session::{RunOptions, Session};
use std::time::Instant;

fn main() -> continuum_nav_core::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("a scenario file");
    let method = args.next().map(|m| Method::parse(&m)).transpose()?;
    let seed = args.next().map(|s| s.parse::<u64>().expect("a seed"));
    let every = args.next().map(|s| s.parse::<usize>().expect("a tick count")).unwrap_or(50);
    let sc = Scenario::from_text(&std::fs::read_to_string(path).expect("readable"))?;
    let mut s = Session::new(&sc, RunOptions { method, seed, record: false })?;
    let mut k = 0;
    while !s.done() {
        let t0 = Instant::now();
        s.step()?;
        let el = t0.elapsed().as_secs_f64() * 1e3;
        if k % every == 0 {
            let info = s.info().map(|i| format!("{:?}", i.mode)).unwrap_or_default();
            if let Some(m) = s.world().camera_map() {
                println!("frame {:.2} ms map {:.2} ms {:?} cells {:?}", 1e3 * m.timing.0, 1e3 * m.timing.1, m.last, m.map.counts());
                // Phantoms: cloud points farther than a voxel diagonal outside every true sphere.
                let diag = 3f64.sqrt() * m.map.config.voxel;
                let spheres = s.world().spheres();
                let pts = s.seen().points.points();
                let out = |p: &nalgebra::Vector3<f64>| spheres.iter().map(|o| (p - o.center).norm() - o.radius).fold(f64::INFINITY, f64::min);
                let phantom: Vec<_> = pts.iter().filter(|p| out(p) > diag).collect();
                let worst = phantom.iter().map(|p| out(p)).fold(0.0, f64::max);
                let near = s.seen().points.len();
                println!("cloud {near} points, {} phantom (worst {:.1} mm outside every sphere)", phantom.len(), 1e3 * worst);
            }
            let mo = s.seen().points.motion();
            let vmax = mo.iter().map(|m| m.velocity.norm()).fold(0.0, f64::max);
            let nbound = mo.iter().filter(|m| m.uncertainty > 0.049).count();
            println!(
                "tick {k} t {:.2} {el:.2} ms clearance {:.1} mm tip {:.1} mm {info} vmax {:.1} mm/s at bound {nbound}",
                s.world().time(),
                1e3 * s.world().clearance(),
                1e3 * s.world().tip_error(),
                1e3 * vmax
            );
        }
        k += 1;
    }
    println!("success {:?}", s.metrics()?.success);
    Ok(())
}
