//! `paper-fig11-11` on the quasi-static rod (issue 24, docs/physics.md; the numbers from
//! `python benches/rod_reach.py`): both goals are equilibria of the rod within the tendon and
//! tension limits, clear of the sphere, so the loop's 0/2 is not the rod's reach; and the 40 mm
//! the rod moves right after the first navigation command is a smooth response of the
//! equilibrium to the command (the +x tendons the initial command leaves slack do nothing when
//! shortened, the taut -x ones bend the rod), not a switch between solution branches.

use nalgebra::Vector3;

use continuum_nav_core::Robot;
use continuum_nav_sim::rod::CosseratStaticPlant;
use continuum_nav_sim::{PlantModel, PlantSpec};

/// The scenario's robot (the default), `[plant]` defaults (E = 2 MPa, gravity, 5e4 N/m up to
/// 50 N), initial command, goals and sphere.
fn spec() -> PlantSpec {
    PlantSpec { model: PlantModel::CosseratStatic, ..PlantSpec::default() }
}
const INITIAL: [f64; 9] = [0.003, -0.0015, -0.0015, 0.002, -0.001, -0.001, 0.0, 0.0, 0.0];
const GOALS: [[f64; 3]; 2] = [[0.09, 0.0, 0.24], [-0.1017074, 0.0, 0.2782177]];
const SPHERE: ([f64; 3], f64) = ([0.0037, 0.01, 0.2672], 0.03);

fn mm(v: [f64; 9]) -> [f64; 9] {
    v.map(|x| 1e-3 * x)
}

/// Least clearance of the centreline at 100 points per segment, grown by the body radius.
fn clearance(plant: &CosseratStaticPlant, robot: &Robot) -> f64 {
    let c = Vector3::from(SPHERE.0);
    (0..=300).map(|k| (plant.point(k as f64 / 100.0) - c).norm()).fold(f64::INFINITY, f64::min) - SPHERE.1 - robot.segments()[0].radius
}

#[test]
fn both_goals_of_paper_fig11_11_are_rod_equilibria_within_the_limits_and_clear_of_the_sphere() {
    let robot = Robot::default_robot();
    // The searches' commands (benches/rod_reach.py, rounded to 0.01 mm): goal 0 with the lowest
    // peak tension found at a 4 mm clearance floor, goal 1 the closest.
    let commands = [
        (mm([-5.29, -10.48, -10.48, -11.36, 14.14, 2.1, -10.55, -2.57, 0.82]), 0.3e-3, 31.0, 20e-3),
        (mm([3.12, -3.56, -3.56, 1.37, -0.23, -0.31, -0.84, 1.24, -0.02]), 0.6e-3, 7.0, 45e-3),
    ];
    for (k, (q, within, tension, clear)) in commands.iter().enumerate() {
        assert!(q.iter().all(|v| v.abs() <= robot.segments()[0].tendon_max), "{q:?}");
        let plant = CosseratStaticPlant::new(&robot, &spec(), q).unwrap();
        let tip = *plant.tips().last().unwrap();
        let dist = (tip - Vector3::from(GOALS[k])).norm();
        let peak = plant.tensions().iter().fold(0.0_f64, |a, &b| a.max(b));
        let c = clearance(&plant, &robot);
        eprintln!("goal {k}: rod tip {:.3} mm from it, peak tension {peak:.2} N, clearance {:.2} mm", 1e3 * dist, 1e3 * c);
        assert!(dist < *within, "goal {k}: {dist:e} m");
        assert!(peak < *tension && peak < spec().max_tension, "goal {k}: {peak} N");
        assert!(c > *clear, "goal {k}: clearance {c} m");
    }
}

#[test]
fn the_rod_moves_smoothly_and_reversibly_along_the_first_navigation_commands_of_paper_fig11_11() {
    let robot = Robot::default_robot();
    let spec = spec();
    // The commanded deviations of the loop as shipped at t = 0.67 s (after 8 navigation ticks
    // from the initial command; benches/rod_reach.py's trace).
    let end = mm([1.598, -1.989, -2.074, 2.047, -2.263, -2.291, -0.328, -1.089, -1.054]);
    let mut plant = CosseratStaticPlant::new(&robot, &spec, &INITIAL).unwrap();
    let start_tip = *plant.tips().last().unwrap();
    // The initial command leaves the +x tendons of segments 0 and 1 slack: nothing lengthens
    // them by the commanded 3 and 2 mm (the rod measures 0.92 and 0.50 mm there).
    assert_eq!(plant.tensions()[0], 0.0);
    assert_eq!(plant.tensions()[3], 0.0);
    let n = 80;
    let path = |f: f64| -> Vec<f64> { INITIAL.iter().zip(&end).map(|(a, b)| a + f * (b - a)).collect() };
    let mut forward = Vec::new();
    for i in 0..=n {
        plant.command(&robot, &path(i as f64 / n as f64)).unwrap();
        forward.push(*plant.tips().last().unwrap());
    }
    let mut worst_back: f64 = 0.0;
    for i in (0..=n).rev() {
        plant.command(&robot, &path(i as f64 / n as f64)).unwrap();
        worst_back = worst_back.max((plant.tips().last().unwrap() - forward[i]).norm());
    }
    let moved = (forward[n] - start_tip).norm();
    let largest = forward.windows(2).map(|w| (w[1] - w[0]).norm()).fold(0.0_f64, f64::max);
    eprintln!("jump: {:.1} mm in {n} steps, largest step {:.3} mm, backward off by {worst_back:.1e} m", 1e3 * moved, 1e3 * largest);
    // About 40 mm toward -x for commands of at most 1.4 mm...
    assert!(moved > 0.035 && forward[n].x < start_tip.x - 0.035, "{moved} m");
    // ...spread evenly over the sweep (a fold would show as one step carrying much of it) and
    // the same way back (no hysteresis, no second branch).
    assert!(largest < 2.0 * moved / n as f64, "{largest} m of {moved} m");
    assert!(worst_back < 1e-8, "{worst_back} m");
    // A slack tendon shortened does not move the rod.
    let mut q = path(0.0);
    let mut fresh = CosseratStaticPlant::new(&robot, &spec, &q).unwrap();
    let before = *fresh.tips().last().unwrap();
    q[0] -= 1e-4;
    fresh.command(&robot, &q).unwrap();
    assert!((fresh.tips().last().unwrap() - before).norm() < 1e-9);
}
