//! Runs a scenario file's closed loop `N` times (for profilers: `valgrind --tool=callgrind`).
//!
//! `cargo run --release -p continuum-nav-sim --example profile_loop -- FILE [N]`

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: profile_loop FILE [N]")?;
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(1);
    let sc = continuum_nav_sim::Scenario::from_text(&std::fs::read_to_string(path)?)?;
    let opts = continuum_nav_sim::RunOptions { method: None, seed: None, record: true };
    let t0 = std::time::Instant::now();
    let mut ticks = 0;
    for _ in 0..n {
        ticks += continuum_nav_sim::run(&sc, opts)?.metrics.ticks;
    }
    println!("{ticks} ticks, {:.2} us per tick", t0.elapsed().as_secs_f64() * 1e6 / ticks as f64);
    Ok(())
}
