//! Why a run with the camera map collides: steps a scenario file (the map on) to its first tick of
//! contact, takes the contact point on the sphere (the point of its surface nearest the body) and
//! reruns the case, printing per tick what each camera's ray to that point met first (the robot's
//! body, the sphere's own front, another sphere, nothing: seen; or out of view), what the map
//! holds there and the map's clearance of the contact ball against the true one. A point the body
//! hid in every frame before contact, with no cell stored, is the body's own shadow (docs/safety.md
//! item 7). `cargo run --release --example shadow_probe -- FILE [METHOD]`.
use continuum_nav_core::map::BodyBall;
use continuum_nav_core::Method;
use continuum_nav_sim::camera::ray_sphere;
use continuum_nav_sim::scenario::Scenario;
use continuum_nav_sim::session::{RunOptions, Session};

/// The balls the map takes as the body at this tick's observation (the state before the step).
fn balls(s: &Session) -> Option<Vec<BodyBall>> {
    let w = s.world();
    let frames = w.robot().frames(w.q(), false);
    w.camera_map().map(|m| m.body_balls(w.robot(), &frames))
}

/// Least true clearance between `body` and the spheres: (clearance, sphere, ball).
fn contact(body: &[BodyBall], spheres: &[continuum_nav_core::obstacles::Sphere]) -> (f64, usize, usize) {
    let mut best = (f64::INFINITY, 0, 0);
    for (i, o) in spheres.iter().enumerate() {
        for (j, b) in body.iter().enumerate() {
            let g = (b.center - o.center).norm() - b.radius - o.radius;
            if g < best.0 {
                best = (g, i, j);
            }
        }
    }
    best
}

fn main() -> continuum_nav_core::Result<()> {
    let mut args = std::env::args().skip(1);
    let path = args.next().expect("a scenario file");
    let method = args.next().map(|m| Method::parse(&m)).transpose()?;
    let sc = Scenario::from_text(&std::fs::read_to_string(path).expect("readable"))?;
    let opts = || RunOptions { method, seed: None, record: false };
    // Pass 1: the first tick of contact.
    let mut s = Session::new(&sc, opts())?;
    let mut hit = None;
    let mut k = 0;
    while !s.done() {
        let body = balls(&s).expect("the map on");
        s.step()?;
        if k == 0 {
            let m = s.world().camera_map().expect("the map on");
            println!("first frame: {:?} stored (occupied, unknown), {} bytes", m.map.counts(), m.map.memory_bytes());
        }
        let (g, i, j) = contact(&body, s.world().spheres());
        if g < 0.0 {
            let o = s.world().spheres()[i];
            let b = body[j];
            let n = (b.center - o.center).normalize();
            hit = Some((k, i, j, o.center + n * o.radius, n));
            println!("contact at tick {k} t {:.2}: sphere {i} (r {:.1} mm), ball {j}, depth {:.2} mm", s.world().time(), 1e3 * o.radius, -1e3 * g);
            break;
        }
        k += 1;
    }
    let Some((kc, si, bj, p, n)) = hit else {
        println!("no contact");
        return Ok(());
    };
    // Pass 2: the same run, the contact point's history.
    let mut s = Session::new(&sc, opts())?;
    let mut last = String::new();
    let mut since = 0;
    let (mut seen_ticks, mut body_ticks) = (0, 0);
    for k in 0..=kc {
        let body = balls(&s).expect("the map on");
        s.step()?;
        let w = s.world();
        let m = w.camera_map().expect("the map on");
        let mut what = Vec::new();
        for cam in &m.cameras {
            let ph = cam.pinhole();
            let Some((_, d)) = ph.project(&p) else {
                what.push("out of view".to_string());
                continue;
            };
            let dir = (p - ph.origin) / d;
            let tb = body.iter().filter_map(|b| ray_sphere(&ph.origin, &dir, &b.center, b.radius)).fold(f64::INFINITY, f64::min);
            let (ts, first) = w
                .spheres()
                .iter()
                .enumerate()
                .filter_map(|(i, o)| ray_sphere(&ph.origin, &dir, &o.center, o.radius).map(|t| (t, i)))
                .fold((f64::INFINITY, usize::MAX), |a, b| if b.0 < a.0 { b } else { a });
            let eps = 1e-3;
            let first_hit = if tb < d - eps && tb < ts {
                body_ticks += 1;
                "body".to_string()
            } else if ts < d - eps {
                if first == si {
                    "the sphere's own front".to_string()
                } else {
                    format!("sphere {first}")
                }
            } else {
                seen_ticks += 1;
                "seen".to_string()
            };
            // The body behind a nearer surface: the point lies in the body's shadow too.
            let body_behind = if tb < d - eps && tb >= ts { " (the body behind it on the ray)" } else { "" };
            what.push(first_hit + body_behind);
        }
        let kinds = [0.0, 0.5, 1.0, 2.0].map(|e| m.map.kind_at(&(p + n * (e * m.map.config.voxel))));
        let ball = body[bj];
        let mapped = m.map.closest(&ball.center).0 - ball.radius;
        let truth = (ball.center - w.spheres()[si].center).norm() - ball.radius - w.spheres()[si].radius;
        let line = format!("{what:?} cells at 0/0.5/1/2 voxels out {kinds:?}");
        if line != last || k == kc || k % 100 == 0 {
            if line != last && k > 0 {
                println!("  ... ticks {since}-{} as above", k - 1);
                since = k;
            }
            println!("tick {k} t {:.2}: {line}; contact ball clearance map {:.1} mm true {:.1} mm", w.time(), 1e3 * mapped, 1e3 * truth);
            last = line;
        }
    }
    println!("ticks (x cameras) the point was seen {seen_ticks}, hidden by the body {body_ticks}, of {}", kc + 1);
    Ok(())
}
