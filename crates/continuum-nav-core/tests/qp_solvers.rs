//! The safety filter's two solvers of the hard program agree: over random projection programs
//! shaped like the navigator's (9 rates, 0-12 rows `J^T n` of a backbone point on segment 1-3,
//! boxes containing 0, nominal commands inside and outside), the active-set answer satisfies the
//! KKT conditions, its duality gap puts it within 1e-6 of the box scale of the optimum, it equals
//! tight Clarabel's within that wherever Clarabel reaches that accuracy, and a hard program that
//! cannot hold is reported infeasible by both; on real navigator states both give the same command.

use continuum_nav_core::navigation::active_set::{project, Projection, Solution};
use continuum_nav_core::navigation::qp::{clarabel_reference, filter_with, Solver};
use continuum_nav_core::navigation::safety::Barrier;
use continuum_nav_core::obstacles::{Obstacles, Sphere};
use continuum_nav_core::{Navigator, NavigatorConfig, Robot};
use nalgebra::Vector3;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Rates of the default robot: 0.2 m/s per m of segment, 0.1 m segments.
const RATE: f64 = 0.02;

struct Instance {
    nominal: Vec<f64>,
    rows: Vec<Barrier>,
    bx: Vec<(f64, f64)>,
}

fn barrier(a: Vec<f64>, bound: f64) -> Barrier {
    let aa = a.iter().map(|v| v * v).sum();
    Barrier { a, bound, aa }
}

/// A row `J^T n` of a point on segment 1-3 (the rates of later segments do not move it), with
/// the bound `|a| * scale * beta`: beta < 0 asks the point to retreat.
fn random_row(rng: &mut ChaCha8Rng, scale: f64) -> Barrier {
    let seg = rng.random_range(1..=3usize);
    let n = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0f64)).normalize();
    let a: Vec<f64> = (0..9).map(|k| if k < 3 * seg { (0..3).map(|d| rng.random_range(-10.0..10.0) * n[d]).sum() } else { 0.0 }).collect();
    let norm = a.iter().map(|v| v * v).sum::<f64>().sqrt();
    barrier(a, norm * scale * rng.random_range(-0.3..1.0))
}

fn random_instance(seed: u64) -> Instance {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    // Boxes containing 0; a rate at a tendon limit has lo = 0 or hi = 0.
    let bx: Vec<(f64, f64)> = (0..9).map(|_| ((rng.random_range(-RATE..0.2 * RATE)).min(0.0), rng.random_range(-0.2 * RATE..RATE).max(0.0))).collect();
    let scale = bx.iter().map(|(lo, hi)| lo.abs().max(hi.abs())).fold(0.0, f64::max).max(1e-12);
    let m = rng.random_range(0..=12usize);
    let rows = (0..m).map(|_| random_row(&mut rng, scale)).collect();
    // Nominal commands inside and outside the box.
    let reach = if rng.random_bool(0.5) { 1.0 } else { 2.5 };
    let nominal = (0..9).map(|_| rng.random_range(-reach * RATE..reach * RATE)).collect();
    Instance { nominal, rows, bx }
}

fn scale_of(bx: &[(f64, f64)]) -> f64 {
    bx.iter().map(|(lo, hi)| lo.abs().max(hi.abs())).fold(0.0, f64::max).max(1e-12)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(a, b)| a * b).sum()
}

/// KKT of `min |u - u_nom|^2` at the active-set answer, to 1e-9 of the scaled, normalised program.
fn check_kkt(inst: &Instance, s: &Solution) -> Result<(), String> {
    let scale = scale_of(&inst.bx);
    for (k, (u, (lo, hi))) in s.u.iter().zip(&inst.bx).enumerate() {
        if !(lo <= u && u <= hi) {
            return Err(format!("rate {k} = {u} outside [{lo}, {hi}]"));
        }
    }
    let mut g: Vec<f64> = s.u.iter().zip(&inst.nominal).map(|(u, u0)| 2.0 * (u - u0)).collect();
    for (i, (r, l)) in inst.rows.iter().zip(&s.rows).enumerate() {
        let gap = (dot(&r.a, &s.u) - r.bound) / (r.aa.sqrt() * scale);
        if gap > 1e-9 {
            return Err(format!("row {i} violated by {gap} (scaled)"));
        }
        if *l < 0.0 || (*l > 0.0 && gap < -1e-9) {
            return Err(format!("row {i}: multiplier {l} with gap {gap}"));
        }
        g.iter_mut().zip(&r.a).for_each(|(g, a)| *g += l * a);
    }
    for (k, (u, (lo, hi))) in s.u.iter().zip(&inst.bx).enumerate() {
        let (up, low) = (s.upper[k], s.lower[k]);
        if up < 0.0 || low < 0.0 || (up > 0.0 && (hi - u) > 1e-9 * scale) || (low > 0.0 && (u - lo) > 1e-9 * scale) {
            return Err(format!("bound {k}: multipliers {up}, {low} at {u} in [{lo}, {hi}]"));
        }
        g[k] += up - low;
    }
    let size = scale + inst.nominal.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    let worst = g.iter().fold(0.0f64, |s, v| s.max(v.abs()));
    if worst > 1e-8 * size {
        return Err(format!("stationarity residual {worst} (size {size})"));
    }
    Ok(())
}

/// How far the active-set answer can be from the exact projection, in box scales, by weak
/// duality alone: its multipliers give a lower bound `g(lambda)` on the optimum, and the
/// objective's Hessian `2 I` gives `|u - u*|^2 <= f(u) - f(u*) <= f(u) - g(lambda)` for a
/// feasible `u` (checked by [`check_kkt`]). A certificate that needs no second solver.
fn certified_distance(inst: &Instance, s: &Solution) -> f64 {
    let n = inst.nominal.len();
    let mut w = vec![0.0; n];
    let mut offset = 0.0;
    for (r, l) in inst.rows.iter().zip(&s.rows) {
        w.iter_mut().zip(&r.a).for_each(|(w, a)| *w += l * a);
        offset += l * r.bound;
    }
    for (k, (lo, hi)) in inst.bx.iter().enumerate() {
        w[k] += s.upper[k] - s.lower[k];
        offset += s.upper[k] * hi - s.lower[k] * lo;
    }
    let f: f64 = s.u.iter().zip(&inst.nominal).map(|(u, u0)| (u - u0) * (u - u0)).sum();
    let g = dot(&w, &inst.nominal) - dot(&w, &w) / 4.0 - offset;
    (f - g).max(0.0).sqrt() / scale_of(&inst.bx)
}

/// How far the filter's Clarabel path (its default 1e-8 tolerances) may be from the exact
/// projection, in box scales: at an ill-conditioned vertex (nearly dependent rows) a residual
/// within its tolerance moves the point that much (measured up to 9e-5 on these programs).
const CLARABEL_DEFAULT: f64 = 2e-4;

/// What one comparison found (differences in box scales).
struct Agreement {
    verdict: Projection,
    /// To Clarabel at tight tolerances; None where it did not converge or stopped farther from
    /// the optimum than the active set's duality certificate allows.
    exact: Option<f64>,
    /// To the filter's Clarabel path; None where that path wrongly called the program infeasible,
    /// or stopped short of the certified optimum (a feasible command of a higher objective).
    path: Option<f64>,
}

/// Runs both solvers (and Clarabel at tight tolerances) on one instance; `Err` names what
/// disagreed.
fn compare(inst: &Instance) -> Result<Agreement, String> {
    let scale = scale_of(&inst.bx);
    let verdict = project(&inst.nominal, &inst.rows, &inst.bx);
    let mut u_cl = inst.nominal.clone();
    let out_cl = filter_with(&mut u_cl, &inst.rows, &inst.bx, Solver::Clarabel);
    let mut u_as = inst.nominal.clone();
    let out_as = filter_with(&mut u_as, &inst.rows, &inst.bx, Solver::ActiveSet);
    if out_cl.failed || out_as.failed {
        return Err(format!("a solver failed: {out_cl:?} / {out_as:?}"));
    }
    let gap = |u: &[f64], v: &[f64]| u.iter().zip(v).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale;
    match &verdict {
        Projection::Solved(s) => {
            check_kkt(inst, s)?;
            // The filter returns the active-set answer itself, or, where the nominal command
            // already holds, the nominal (the projection of a feasible point is that point, up
            // to the rounding of the active set's arithmetic).
            let returned = if out_as.filtered { u_as == s.u } else { u_as == inst.nominal && gap(&s.u, &inst.nominal) <= 1e-12 };
            if out_as.infeasible || !returned {
                return Err(format!("the filter did not return the active-set answer: {out_as:?}"));
            }
            let certified = certified_distance(inst, s);
            if certified > 1e-6 {
                return Err(format!("the duality gap allows {certified} box scales from the optimum"));
            }
            // Tight Clarabel may stop short of 1e-12 on an ill-conditioned vertex (counted by the caller).
            let reference = clarabel_reference(&inst.nominal, &inst.rows, &inst.bx);
            let mut exact = reference.as_ref().map(|r| gap(&u_as, r));
            if exact.is_some_and(|e| e > 1e-6) {
                // Farther than the certificate allows (at most 1e-6, above): the optimum lies
                // within `certified` of the active-set answer, so Clarabel's point is the one off.
                exact = None;
            }
            if out_cl.infeasible {
                // The Clarabel path stopped its hard program short and its slack program (penalty
                // below the large multipliers of an ill-conditioned vertex) violates a row; the
                // program is feasible: the active-set answer satisfies every row (KKT check above).
                return Ok(Agreement { verdict, exact, path: None });
            }
            let path = gap(&u_as, &u_cl);
            let widest = inst.rows.iter().map(|r| r.aa.sqrt()).fold(0.0, f64::max);
            let objective = |u: &[f64]| u.iter().zip(&inst.nominal).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            let holds = |u: &[f64]| inst.rows.iter().all(|r| (dot(&r.a, u) - r.bound) / (r.aa.sqrt() * scale) <= 1e-9);
            if path > CLARABEL_DEFAULT && !out_cl.infeasible && holds(&u_cl) && objective(&u_cl) > objective(&u_as) {
                // Clarabel's default tolerances stopped short along a flat direction of the
                // objective: its command holds every row and costs more than the certified
                // active-set answer, so it is the one off (seed 14470807360251538271, found by a
                // CI run: 2.65e-3 box scales away, its objective 1.3e-8 above; tight Clarabel
                // does not converge there). Counted by the caller.
                return Ok(Agreement { verdict, exact, path: None });
            }
            if path > CLARABEL_DEFAULT
                || out_as.filtered != out_cl.filtered
                || out_as.rows != out_cl.rows
                || (out_as.violation - out_cl.violation).abs() > CLARABEL_DEFAULT * scale * widest
            {
                return Err(format!("the Clarabel path differs by {path} box scales: {out_as:?} vs {out_cl:?}"));
            }
            Ok(Agreement { verdict, exact, path: Some(path) })
        }
        Projection::Infeasible => {
            if !out_cl.infeasible || !out_as.infeasible {
                return Err(format!("infeasible for the active set, not for the filter: {out_cl:?} / {out_as:?}"));
            }
            // The same slack program answers both.
            if u_as != u_cl {
                return Err("the slack program's answers differ".into());
            }
            Ok(Agreement { verdict, exact: Some(0.0), path: Some(0.0) })
        }
        Projection::Unknown => Err("the active set could not certify an answer".into()),
    }
}

/// An instance whose hard program cannot hold: a row pair `a.u <= b1`, `-a.u <= b2` with
/// `b1 + b2 < 0`, or one row beyond the box.
fn infeasible_instance(seed: u64) -> Instance {
    let mut inst = random_instance(seed);
    let mut rng = ChaCha8Rng::seed_from_u64(seed ^ 0x9e37_79b9);
    let scale = scale_of(&inst.bx);
    let r = random_row(&mut rng, scale);
    let norm = r.aa.sqrt();
    let gap = norm * scale * rng.random_range(0.01..0.5);
    if rng.random_bool(0.5) {
        let b1 = r.bound;
        let back: Vec<f64> = r.a.iter().map(|v| -v).collect();
        inst.rows.push(r);
        inst.rows.push(barrier(back, -b1 - gap));
    } else {
        let least: f64 = r.a.iter().zip(&inst.bx).map(|(a, (lo, hi))| (a * lo).min(a * hi)).sum();
        inst.rows.push(barrier(r.a, least - gap));
    }
    let at = rng.random_range(0..inst.rows.len());
    let last = inst.rows.len() - 1;
    inst.rows.swap(at, last);
    inst
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]
    #[test]
    fn the_active_set_answer_is_clarabels_and_satisfies_kkt(seed in any::<u64>()) {
        let inst = random_instance(seed);
        if let Err(e) = compare(&inst) {
            prop_assert!(false, "seed {seed}: {e}");
        }
    }

    #[test]
    fn hard_programs_that_cannot_hold_are_infeasible_for_both(seed in any::<u64>()) {
        let inst = infeasible_instance(seed);
        match compare(&inst) {
            Ok(Agreement { verdict: Projection::Infeasible, .. }) => {}
            Ok(other) => prop_assert!(false, "seed {seed}: {:?}", other.verdict),
            Err(e) => prop_assert!(false, "seed {seed}: {e}"),
        }
    }
}

/// The random programs are not vacuous: over 3000 seeded ones, each kind of answer occurs (only
/// the box active, one active row, several, an infeasible program), and none is left uncertified.
#[test]
fn random_programs_cover_every_kind_of_answer() {
    let (mut box_only, mut one, mut several, mut infeasible) = (0, 0, 0, 0);
    let (mut exact, mut path, mut unconverged, mut path_wrong) = (0.0f64, 0.0f64, 0, 0);
    for seed in 0..3000u64 {
        let inst = random_instance(seed);
        let found = compare(&inst).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
        match found.exact {
            Some(e) => exact = exact.max(e),
            None => unconverged += 1,
        }
        match found.path {
            Some(p) => path = path.max(p),
            None => path_wrong += 1,
        }
        match found.verdict {
            Projection::Solved(s) => match s.rows.iter().filter(|l| **l > 0.0).count() {
                0 => box_only += 1,
                1 => one += 1,
                _ => several += 1,
            },
            Projection::Infeasible => infeasible += 1,
            Projection::Unknown => unreachable!(),
        }
    }
    eprintln!(
        "3000 programs: {box_only} box only, {one} one active row, {several} several, {infeasible} infeasible; largest difference / box scale: \
         {exact:e} to tight Clarabel ({unconverged} where it did not converge or stopped short), {path:e} to the Clarabel path ({path_wrong} feasible \
         programs it called infeasible or stopped short on)"
    );
    assert!(box_only > 20 && one > 100 && several > 300 && infeasible > 50, "{box_only} / {one} / {several} / {infeasible}");
    assert!(unconverged <= 30, "tight Clarabel did not converge on {unconverged} of 3000: the comparison is too thin");
    assert!(path_wrong <= 30, "the Clarabel path was wrong on {path_wrong} of 3000: the comparison is too thin");
}

/// The program a CI run found: the active-set answer is certified and the better one, the
/// Clarabel path's command 2.65e-3 box scales from it, feasible and costlier.
#[test]
fn a_clarabel_path_that_stops_short_is_told_from_a_wrong_active_set() {
    let inst = random_instance(14470807360251538271);
    let found = compare(&inst).unwrap_or_else(|e| panic!("{e}"));
    assert!(matches!(found.verdict, Projection::Solved(_)));
    assert!(found.path.is_none(), "the Clarabel path is within its tolerance here: {:?}", found.path);
}

/// Three spheres around the bench state's body, all within the barrier distance.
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

/// Closed-loop ticks of the default (guarded) navigator with each solver, fed the same states:
/// the bench state among three spheres, then random states and sphere sets; both give the same
/// command (within the Clarabel path's accuracy, [`CLARABEL_DEFAULT`] of the rate limit) and
/// report the same filter outcome.
#[test]
fn navigator_commands_agree_between_the_solvers() {
    let robot = Robot::default_robot();
    let dt = 0.01;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut filtered, mut ticks, mut largest) = (0, 0, 0.0f64);
    for case in 0..12 {
        let (mut q, obs): (Vec<f64>, Obstacles) = if case == 0 {
            (vec![0.004, -0.002, -0.001, -0.003, 0.001, 0.002, 0.001, 0.002, -0.003], three_spheres())
        } else {
            let q: Vec<f64> = (0..9).map(|_| rng.random_range(-0.008..0.008)).collect();
            let frames = robot.frames(&q, false);
            let spheres = (0..3)
                .map(|_| {
                    let sigma = rng.random_range(0.3..3.0);
                    let p = robot.position_at(&frames, sigma);
                    let dir = Vector3::new(rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0), rng.random_range(-0.3..0.3f64)).normalize();
                    let radius = rng.random_range(0.008..0.02);
                    Sphere::new(p + dir * (robot.radius_at(sigma) + radius + rng.random_range(0.003..0.02)), radius)
                })
                .collect();
            (q, Obstacles { spheres, points: Default::default() })
        };
        let goal = Vector3::new(rng.random_range(-0.08..0.08), rng.random_range(-0.08..0.08), rng.random_range(0.15..0.28));
        let mut nav_as = Navigator::new(robot.clone(), NavigatorConfig::default(), goal, dt).unwrap();
        let mut nav_cl = nav_as.clone();
        nav_cl.set_qp_solver(Solver::Clarabel);
        let (mut u_as, mut u_cl) = (vec![0.0; 9], vec![0.0; 9]);
        for tick in 0..40 {
            let i_as = nav_as.command(&q, &obs, &mut u_as).unwrap();
            let i_cl = nav_cl.command(&q, &obs, &mut u_cl).unwrap();
            let diff = u_as.iter().zip(&u_cl).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            largest = largest.max(diff / RATE);
            assert!(diff <= CLARABEL_DEFAULT * RATE, "case {case} tick {tick}: commands differ by {diff}: {u_as:?} vs {u_cl:?}");
            assert_eq!((i_as.filtered, i_as.infeasible, i_as.barriers), (i_cl.filtered, i_cl.infeasible, i_cl.barriers), "case {case} tick {tick}");
            filtered += usize::from(i_as.filtered);
            ticks += 1;
            q.iter_mut().zip(&u_cl).for_each(|(q, u)| *q += dt * u);
        }
    }
    eprintln!("{filtered} of {ticks} navigator ticks filtered; largest command difference {largest:e} of the rate limit");
    assert!(filtered >= ticks / 4, "the QP was active on only {filtered} of {ticks} ticks");
}

/// The program on which tight Clarabel once stopped 1.02e-6 box scales from the active-set
/// answer (a proptest draw): the active set's duality certificate puts the optimum closer to it
/// than Clarabel's point is, so Clarabel's is the one off.
#[test]
fn where_tight_clarabel_stops_short_the_certificate_decides() {
    let inst = random_instance(13435638428768390435);
    let found = compare(&inst).unwrap_or_else(|e| panic!("{e}"));
    let Projection::Solved(s) = &found.verdict else { panic!("expected a solution") };
    let certified = certified_distance(&inst, s);
    let reference = clarabel_reference(&inst.nominal, &inst.rows, &inst.bx).expect("Clarabel converges here");
    let off = reference.iter().zip(&s.u).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max) / scale_of(&inst.bx);
    eprintln!("certified within {certified:e}, tight Clarabel {off:e} box scales away");
    assert!(certified < off, "the certificate {certified} does not separate the answers ({off})");
}

/// A program whose nominal command already holds every row, on which the active set's answer
/// differs from the nominal by one rounding (a proptest draw): the filter returns the nominal.
#[test]
fn a_command_that_holds_is_returned_as_it_is() {
    let inst = random_instance(10101451774698994098);
    compare(&inst).unwrap_or_else(|e| panic!("{e}"));
    let mut u = inst.nominal.clone();
    let out = filter_with(&mut u, &inst.rows, &inst.bx, Solver::ActiveSet);
    assert!(!out.filtered && u == inst.nominal);
}
