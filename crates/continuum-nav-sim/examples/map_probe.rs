//! Steps a scenario file with the camera map and prints, every 50 ticks, what the map did and
//! what the navigator did (a probe for tuning the map; `cargo run --release --example map_probe -- FILE`).
use continuum_nav_sim::scenario::Scenario;
use continuum_nav_sim::session::{RunOptions, Session};
use std::time::Instant;

fn main() -> continuum_nav_core::Result<()> {
    let path = std::env::args().nth(1).expect("a scenario file");
    let sc = Scenario::from_text(&std::fs::read_to_string(path).expect("readable"))?;
    let mut s = Session::new(&sc, RunOptions::default())?;
    let mut k = 0;
    while !s.done() {
        let t0 = Instant::now();
        s.step()?;
        let el = t0.elapsed().as_secs_f64() * 1e3;
        if k % 50 == 0 {
            let info = s.info().map(|i| format!("{:?}", i.mode)).unwrap_or_default();
            let m = s
                .world()
                .camera_map()
                .map(|m| {
                    format!(
                        "frame {:.2} ms map {:.2} ms {:?} cells {:?} {} B",
                        1e3 * m.timing.0,
                        1e3 * m.timing.1,
                        m.last,
                        m.map.counts(),
                        m.map.memory_bytes()
                    )
                })
                .unwrap_or_default();
            println!("{m}");
            let mo = s.seen().points.motion();
            let vmax = mo.iter().map(|m| m.velocity.norm()).fold(0.0, f64::max);
            let umean = mo.iter().map(|m| m.uncertainty).sum::<f64>() / mo.len().max(1) as f64;
            let nbound = mo.iter().filter(|m| m.uncertainty > 0.049).count();
            println!("motion: vmax {:.1} mm/s, u mean {:.1} mm/s, at bound {nbound}", 1e3 * vmax, 1e3 * umean);
            println!(
                "tick {k} {el:.2} ms cloud {} clearance {:.1} mm tip {:.1} mm {info}",
                s.seen().points.len(),
                1e3 * s.world().clearance(),
                1e3 * s.world().tip_error()
            );
        }
        k += 1;
    }
    println!("{:?}", s.metrics()?.success);
    Ok(())
}
