//! Criterion benchmarks of the hot path: poses + Jacobians, one EKF step, one navigator
//! command (the whole closed loop is benchmarked in continuum-nav-sim).

use continuum_nav_core::estimation::{EkfSettings, MultistageEkf};
use continuum_nav_core::navigation::qp;
use continuum_nav_core::obstacles::{Obstacles, Sphere};
use continuum_nav_core::{Method, Navigator, NavigatorConfig, Robot};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::Vector3;
use std::hint::black_box;

const Q: [f64; 9] = [0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003];

fn kinematics(c: &mut Criterion) {
    let r = Robot::default_robot();
    let sigmas: Vec<f64> = (0..16).map(|k| 3.0 * k as f64 / 15.0).collect();
    let mut jac = vec![0.0; 27];
    c.bench_function("pose+jacobian, 3 segments, 16 points", |b| {
        b.iter(|| {
            let f = r.frames(black_box(&Q), true);
            let mut acc = 0.0;
            for &s in &sigmas {
                acc += r.pose_jacobian_at(&f, s, &mut jac).p[0] + jac[4];
            }
            acc
        })
    });
}

fn ekf(c: &mut Criterion) {
    let r = Robot::default_robot();
    let mut s = EkfSettings::new(9, 0.01, 1e-10, 1e-6, 2e-3);
    s.all_segments = true;
    let mut f = MultistageEkf::new(r.clone(), s, &Q).unwrap();
    let y: Vec<f64> = r.tips(&Q).unwrap().iter().flat_map(|p| p.iter().copied().collect::<Vec<_>>()).collect();
    let u = [1e-4; 9];
    c.bench_function("EKF step, 3 segments active", |b| b.iter(|| f.step(black_box(&u), black_box(&y)).map(|x| x[0]).unwrap()));
}

fn navigator(c: &mut Criterion) {
    let r = Robot::default_robot();
    let obs = Obstacles { spheres: vec![Sphere::new(Vector3::new(0.04, 0.0, 0.15), 0.02)], points: Default::default() };
    let mut u = vec![0.0; 9];
    for m in [Method::Guarded, Method::Electric, Method::Magnetic] {
        let spec = NavigatorConfig { method: m, ..Default::default() };
        let mut nav = Navigator::new(r.clone(), spec, Vector3::new(0.05, 0.0, 0.25), 0.01).unwrap();
        c.bench_function(&format!("navigator command, {}, 15 PSPs, 1 sphere", m.name()), |b| {
            b.iter(|| nav.command(black_box(&Q), &obs, &mut u).map(|i| i.v_goal[0]).unwrap())
        });
    }
}

/// Three spheres around the state `Q`'s body, all within the barrier distance.
fn three_spheres() -> Obstacles {
    Obstacles {
        spheres: vec![
            Sphere::new(Vector3::new(0.035, 0.0, 0.15), 0.02),
            Sphere::new(Vector3::new(-0.03, 0.02, 0.22), 0.015),
            Sphere::new(Vector3::new(0.0, -0.035, 0.08), 0.015),
        ],
        points: Default::default(),
    }
}

fn guarded_three_spheres(c: &mut Criterion) {
    let r = Robot::default_robot();
    let obs = three_spheres();
    let mut nav = Navigator::new(r.clone(), NavigatorConfig::default(), Vector3::new(0.05, 0.0, 0.25), 0.01).unwrap();
    let mut u = vec![0.0; 9];
    assert!(nav.command(&Q, &obs, &mut u).unwrap().filtered, "the bench state must activate the QP");
    c.bench_function("navigator command, guarded, 3 spheres (QP active)", |b| {
        b.iter(|| nav.command(black_box(&Q), &obs, &mut u).map(|i| i.v_goal[0]).unwrap())
    });
    // The same with Clarabel for the hard program (the solver before the active set).
    nav.set_qp_solver(qp::Solver::Clarabel);
    c.bench_function("navigator command, guarded, 3 spheres (QP active), clarabel", |b| {
        b.iter(|| nav.command(black_box(&Q), &obs, &mut u).map(|i| i.v_goal[0]).unwrap())
    });
}

/// `qp::filter` alone on the 3-sphere rows of the bench state, with each solver.
fn qp_filter(c: &mut Criterion) {
    use continuum_nav_core::control::rate_box_within;
    use continuum_nav_core::navigation::safety::{barriers, guarded_pairs_with};
    use continuum_nav_core::navigation::LIMIT_BAND;
    use continuum_nav_core::obstacles::closest_contacts;
    let r = Robot::default_robot();
    let cfg = NavigatorConfig::default();
    let obs = three_spheres();
    let dense = r.backbone_sigmas(10);
    let frames = r.frames(&Q, true);
    let contacts = closest_contacts(&r, &frames, &obs, &dense, true);
    let rows = barriers(&r, &frames, &obs, &cfg, &guarded_pairs_with(&r, &frames, &obs, &dense, &contacts, true, cfg.barrier_margin));
    let bx = rate_box_within(&r, &Q, 0.01, LIMIT_BAND);
    // A nominal command toward every guarded sphere at the rate limit, so that every row cuts it.
    let mut u0 = vec![0.0; 9];
    for row in &rows {
        u0.iter_mut().zip(&row.a).for_each(|(u, a)| *u += a / row.aa.sqrt());
    }
    let top = u0.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    u0.iter_mut().for_each(|u| *u *= 0.02 / top);
    for (name, solver) in [("active set", qp::Solver::ActiveSet), ("clarabel", qp::Solver::Clarabel)] {
        let mut u = u0.clone();
        let out = qp::filter_with(&mut u, &rows, &bx, solver);
        assert!(out.filtered && !out.infeasible, "{out:?}");
        c.bench_function(&format!("qp filter, 3 spheres ({} rows), {name}", rows.len()), |b| {
            b.iter(|| {
                u.copy_from_slice(&u0);
                qp::filter_with(black_box(&mut u), &rows, &bx, solver).rows
            })
        });
    }
}

fn safety_filter(c: &mut Criterion) {
    use continuum_nav_core::navigation::safety::{barriers, enforce, guarded_pairs};
    use continuum_nav_core::obstacles::closest_contacts;
    let r = Robot::default_robot();
    let cfg = NavigatorConfig::default();
    let obs = three_spheres();
    let dense = r.backbone_sigmas(10);
    let u0 = vec![0.02, -0.01, -0.01, 0.02, -0.01, -0.01, 0.02, -0.01, -0.01];
    c.bench_function("safety filter, 3 spheres (pairs, barriers, enforce)", |b| {
        b.iter(|| {
            let frames = r.frames(black_box(&Q), true);
            let contacts = closest_contacts(&r, &frames, &obs, &dense, true);
            let guarded = guarded_pairs(&r, &frames, &obs, &dense, &contacts, cfg.barrier_margin);
            let rows = barriers(&r, &frames, &obs, &cfg, &guarded);
            let mut u = u0.clone();
            enforce(&r, &Q, 0.01, &rows, &mut u);
            u[0]
        })
    });
}

criterion_group!(benches, kinematics, ekf, navigator, guarded_three_spheres, qp_filter, safety_filter);
criterion_main!(benches);
