//! Criterion benchmarks of point-cloud obstacles against cloud size (10^3 .. 10^6 points sampled
//! on the surfaces of three spheres around the body, all within the barrier distance): the index
//! build (once per sensor frame) and one guarded navigator command on the built cloud (once per
//! tick, the safety rows and the QP included), beside the linear scan for the smaller clouds.

use continuum_nav_core::obstacles::{Obstacles, PointCloud};
use continuum_nav_core::{Navigator, NavigatorConfig, Robot};
use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::Vector3;
use std::hint::black_box;

const Q: [f64; 9] = [0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003];
const SIZES: [usize; 4] = [1_000, 10_000, 100_000, 1_000_000];

/// `m` points on the three spheres of the `three_spheres` fixture of `core.rs` (Fibonacci lattices).
fn cloud_points(m: usize) -> Vec<Vector3<f64>> {
    let spheres = [(Vector3::new(0.035, 0.0, 0.15), 0.02), (Vector3::new(-0.03, 0.02, 0.22), 0.015), (Vector3::new(0.0, -0.035, 0.08), 0.015)];
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let per = m / spheres.len();
    spheres
        .iter()
        .flat_map(|(c, r)| {
            (0..per).map(move |k| {
                let z = 1.0 - 2.0 * (k as f64 + 0.5) / per as f64;
                let s = (1.0 - z * z).sqrt();
                let a = golden * k as f64;
                c + Vector3::new(s * a.cos(), s * a.sin(), z) * *r
            })
        })
        .collect()
}

fn build(c: &mut Criterion) {
    let mut g = c.benchmark_group("cloud index build");
    g.sample_size(10);
    for m in SIZES {
        let pts = cloud_points(m);
        g.bench_with_input(BenchmarkId::new("box tree", m), &pts, |b, pts| b.iter(|| PointCloud::new(black_box(pts.clone())).len()));
        let rows: Vec<[f64; 3]> = pts.iter().map(|p| [p.x, p.y, p.z]).collect();
        g.bench_with_input(BenchmarkId::new("kiddo", m), &rows, |b, rows| b.iter(|| ImmutableKdTree::<f64, 3>::new_from_slice(black_box(rows)).size()));
    }
    g.finish();
}

fn command(c: &mut Criterion) {
    let r = Robot::default_robot();
    let mut u = vec![0.0; 9];
    let mut g = c.benchmark_group("cloud guarded command");
    g.sample_size(20);
    for m in SIZES {
        let pts = cloud_points(m);
        let mut clouds = vec![("indexed", PointCloud::new(pts.clone()))];
        if m <= 10_000 {
            clouds.push(("scan", PointCloud::unindexed(pts)));
        }
        for (label, cloud) in clouds {
            let obs = Obstacles { spheres: vec![], points: cloud };
            // A fresh navigator per command: one tick of a robot that is making progress (the
            // same state over and over would stall and plan escapes every 100 ticks).
            let nav = Navigator::new(r.clone(), NavigatorConfig::default(), Vector3::new(0.05, 0.0, 0.25), 0.01).unwrap();
            g.bench_with_input(BenchmarkId::new(label, m), &obs, |b, obs| {
                b.iter_batched(|| nav.clone(), |mut nav| nav.command(black_box(&Q), obs, &mut u).map(|i| i.barriers).unwrap(), BatchSize::SmallInput)
            });
        }
    }
    g.finish();
}

fn nearest(c: &mut Criterion) {
    let r = Robot::default_robot();
    let frames = r.frames(&Q, false);
    let body: Vec<Vector3<f64>> = r.backbone_sigmas(10).iter().map(|&s| r.position_at(&frames, s)).collect();
    let mut g = c.benchmark_group("cloud nearest point, 31 backbone points");
    g.sample_size(20);
    for m in SIZES {
        let pts = cloud_points(m);
        let cloud = PointCloud::new(pts.clone());
        g.bench_with_input(BenchmarkId::new("box tree", m), &cloud, |b, cloud| b.iter(|| body.iter().map(|x| cloud.nearest(black_box(x)).0).sum::<f64>()));
        // The alternative measured: kiddo's k-d tree (prunes by splitting planes only).
        let rows: Vec<[f64; 3]> = pts.iter().map(|p| [p.x, p.y, p.z]).collect();
        let kd: ImmutableKdTree<f64, 3> = ImmutableKdTree::new_from_slice(&rows);
        g.bench_with_input(BenchmarkId::new("kiddo", m), &kd, |b, kd| {
            b.iter(|| body.iter().map(|x| kd.nearest_one::<SquaredEuclidean>(black_box(&[x.x, x.y, x.z])).distance.sqrt()).sum::<f64>())
        });
    }
    g.finish();
}

criterion_group!(benches, build, command, nearest);
criterion_main!(benches);
