//! The quasi-static Cosserat plant as a line server, for searches over tendon commands from
//! Python (benches/rod_reach.py): one plant kept warm across requests, so that each request is a
//! warm-started tick, as in the closed loop, or a cold start from the straight rod.
//!
//! First stdin line: `{"robot": {[robot] keys}, "plant": {[plant] keys}, "q0": [3N]}` (the
//! scenario format's tables, e.g. `"robot": {"segment": [{"length", "tendon_offset", ...}...]}`);
//! every further line `{"q": [3N], "cold": bool}` (cold: a new plant built at q, ramped from the
//! straight rod, which then serves the next requests). Every reply is one
//! stdout line `{"ok", "error", "q_cmd", "q", "tips", "points", "tensions"}` (points at 50 per
//! segment); on an error the plant keeps its last equilibrium.

use std::io::{BufRead, Write};

use continuum_nav_sim::rod::CosseratStaticPlant;
use continuum_nav_sim::scenario::RobotSpec;
use continuum_nav_sim::{Plant, PlantSpec};
use serde::Deserialize;

#[derive(Deserialize)]
struct Init {
    robot: RobotSpec,
    plant: PlantSpec,
    q0: Vec<f64>,
}

#[derive(Deserialize)]
struct Request {
    q: Vec<f64>,
    #[serde(default)]
    cold: bool,
}

fn reply(plant: &CosseratStaticPlant, n: usize, error: Option<String>) -> serde_json::Value {
    let per = 50;
    let points: Vec<[f64; 3]> = (0..=per * n).map(|k| plant.point(k as f64 / per as f64).into()).collect();
    let tips: Vec<[f64; 3]> = plant.tips().iter().map(|p| (*p).into()).collect();
    serde_json::json!({
        "ok": error.is_none(), "error": error, "q_cmd": plant.commanded(), "q": plant.q(),
        "tips": tips, "points": points, "tensions": plant.tensions(),
    })
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let stdin = std::io::stdin();
    let mut lines = stdin.lock().lines();
    let Some(first) = lines.next() else {
        return Err("stdin: expected the init line {robot, plant, q0}".into());
    };
    let init: Init = serde_json::from_str(&first?)?;
    let robot = init.robot.build()?;
    let n = robot.n_segments();
    let mut plant = CosseratStaticPlant::new(&robot, &init.plant, &init.q0)?;
    let mut out = std::io::stdout().lock();
    writeln!(out, "{}", reply(&plant, n, None))?;
    out.flush()?;
    for line in lines {
        let req: Request = serde_json::from_str(&line?)?;
        let error = if req.cold {
            match CosseratStaticPlant::new(&robot, &init.plant, &req.q) {
                Ok(p) => {
                    plant = p;
                    None
                }
                Err(e) => Some(e.to_string()),
            }
        } else {
            plant.command(&robot, &req.q).err().map(|e| e.to_string())
        };
        writeln!(out, "{}", reply(&plant, n, error))?;
        out.flush()?;
    }
    Ok(())
}
