//! Criterion benchmark of the guarded navigator's escape planner per control tick while it plans
//! ([`continuum_nav_core::navigation::escape`]): a tick of the goal-state search
//! (`IK_PER_TICK` = 2 inverse-kinematics solves, each kept state checked for clearance) and a tick
//! of the tree growth (`CHECKS_PER_TICK` state checks, one clearance evaluation of every sensed
//! obstacle each), on the default robot stalled behind a sphere (the escape unit test's
//! world) plus two more spheres, so that the trees take several ticks to join. Each measured tick
//! starts from a copy of the planner's state at that phase (the copy is not timed).

use continuum_nav_core::navigation::escape::{Escape, CHECKS_PER_TICK, STALL_TICKS};
use continuum_nav_core::obstacles::{Obstacles, Sphere};
use continuum_nav_core::Robot;
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};
use nalgebra::Vector3;
use std::hint::black_box;

/// The clearance planned states keep \[m\] (the default barrier margin plus the path slack).
const CLEAR: f64 = 0.0045;

fn world() -> Obstacles {
    Obstacles {
        spheres: vec![
            Sphere::new(Vector3::new(0.05, 0.0, 0.2), 0.02),
            Sphere::new(Vector3::new(0.0, 0.045, 0.17), 0.015),
            Sphere::new(Vector3::new(-0.04, -0.03, 0.14), 0.015),
        ],
        points: Default::default(),
    }
}

/// The escape's state at the first tick of each planning phase, and the tree ticks the plan took.
fn snapshots(r: &Robot, q: &[f64], goal: &Vector3<f64>, tip_error: f64, obs: &Obstacles) -> (Escape, Escape, usize) {
    let mut esc = Escape::default();
    let (mut goals, mut trees, mut tree_ticks) = (None, None, 0);
    for _ in 0..STALL_TICKS + 5000 {
        match esc.phase() {
            Some("goal states") if goals.is_none() => goals = Some(esc.clone()),
            Some("trees") => {
                if trees.is_none() {
                    trees = Some(esc.clone());
                }
                tree_ticks += 1;
            }
            _ => {}
        }
        if esc.update(r, q, goal, tip_error, obs, CLEAR, &[]).is_some() {
            break;
        }
    }
    (goals.expect("the goal-state search started"), trees.expect("the trees grew"), tree_ticks)
}

fn planning_tick(c: &mut Criterion) {
    let r = Robot::default_robot();
    let q = vec![0.0; 9];
    let q_goal = [-0.006, 0.003, 0.003, -0.006, 0.003, 0.003, 0.0, 0.0, 0.0];
    let goal = r.pose(&q_goal, 3.0).unwrap().p;
    let tip_error = (r.pose(&q, 3.0).unwrap().p - goal).norm();
    let obs = world();
    let (goals, trees, tree_ticks) = snapshots(&r, &q, &goal, tip_error, &obs);
    println!("escape plan: {tree_ticks} tree tick(s) to a path");
    let mut g = c.benchmark_group("escape planning tick, 3 segments, 3 spheres");
    g.bench_function("goal-state search (2 IK solves)", |b| {
        b.iter_batched(|| goals.clone(), |mut e| e.update(&r, black_box(&q), &goal, tip_error, &obs, CLEAR, &[]).is_some(), BatchSize::SmallInput)
    });
    g.bench_function(format!("tree growth ({CHECKS_PER_TICK} state checks)"), |b| {
        b.iter_batched(|| trees.clone(), |mut e| e.update(&r, black_box(&q), &goal, tip_error, &obs, CLEAR, &[]).is_some(), BatchSize::SmallInput)
    });
    g.finish();
}

criterion_group!(benches, planning_tick);
criterion_main!(benches);
