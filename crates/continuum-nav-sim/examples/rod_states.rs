//! Equilibria of the quasi-static Cosserat plant for given tendon commands, as JSON (used by
//! benches/rod_checks.py to compare against the PyElastica rod).
//!
//! stdin: `{"robot": {[robot] keys}, "plant": {[plant] keys}, "states": [[q (3N)]...]}`
//! (the scenario format's tables); stdout: per state `{"q", "tips", "points", "sigmas", "tensions"}`
//! (points at 20 per segment).

use std::io::Read;

use continuum_nav_sim::rod::CosseratStaticPlant;
use continuum_nav_sim::scenario::RobotSpec;
use continuum_nav_sim::{Backbone, Plant, PlantSpec};
use serde::Deserialize;

#[derive(Deserialize)]
struct Input {
    robot: RobotSpec,
    plant: PlantSpec,
    states: Vec<Vec<f64>>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut text = String::new();
    std::io::stdin().read_to_string(&mut text)?;
    let input: Input = serde_json::from_str(&text)?;
    let robot = input.robot.build()?;
    let sigmas = robot.backbone_sigmas(20);
    let mut out = Vec::new();
    for q in &input.states {
        let mut plant = CosseratStaticPlant::new(&robot, &input.plant, q)?;
        let body = plant.body(&robot)?;
        let points: Vec<[f64; 3]> = sigmas.iter().map(|&s| body.point(&robot, s).into()).collect();
        let tips: Vec<[f64; 3]> = body.tips(&robot).iter().map(|p| (*p).into()).collect();
        out.push(serde_json::json!({
            "q": plant.q(), "tips": tips, "points": points, "sigmas": sigmas,
            "tensions": plant.tensions(),
        }));
    }
    println!("{}", serde_json::to_string(&out)?);
    Ok(())
}
