"""Steady states of the quasi-static Cosserat plant (``cosserat-static``, Rust) against the dynamic
PyElastica rod (``continuum_nav.physics.CosseratPlant``) for a few held tendon commands.

For each command the PyElastica rod starts in the constant-curvature shape of the command, is
held at it for ``--settle`` seconds (so that it settles, damped) and is read out: segment tips,
backbone at 20 points per segment, tendon deviations measured on the rod and tensions. The Rust
plant solves the equilibrium of the same command (crates/continuum-nav-sim/examples/rod_states.rs,
built by cargo). Prints one line per state and element count and writes docs/physics/rod_checks.json.

    python benches/rod_checks.py [--elements 10 20] [--settle 3.0]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

import numpy as np

import continuum_nav as cn
from continuum_nav.physics import CosseratPlant, PlantParams

ROOT = Path(__file__).resolve().parents[1]

#: The [plant] defaults (the README's Cosserat settings): E = 2 MPa, rod of the body radius,
#: tendons 5e4 N/m up to 50 N, gravity along -z.
PLANT = {"youngs_modulus": 2e6, "poisson_ratio": 0.5, "density": 1100.0, "rod_radius": 0.0, "damping": 5.0,
         "gravity": True, "tension_gain": 5e4, "max_tension": 50.0}

#: Held tendon commands (3N) [m] of the chapter's robot (3 x 0.1 m, d = 10 mm).
STATES = {
    "straight (weight only)": [0.0] * 9,
    "segment 0 bent": [-0.004, 0.002, 0.002] + [0.0] * 6,
    "all bent toward +x": [-0.003, 0.0015, 0.0015] * 3,
    "S-shape": [-0.004, 0.002, 0.002, 0.004, -0.002, -0.002, 0.0, 0.0, 0.0],
    "spatial": [-0.004, 0.002, 0.002, 0.002, -0.004, 0.002, 0.002, 0.002, -0.004],
}


def rust_states(robot, plant: dict, states: list[list[float]], gravity: bool) -> list[dict]:
    """Equilibria of the Rust plant (runs the rod_states example through cargo)."""
    payload = {"robot": {"segment": robot.segments},
               "plant": {**{k: v for k, v in plant.items() if k != "damping"}, "model": "cosserat-static", "gravity": gravity},
               "states": states}
    cmd = ["cargo", "run", "--release", "-q", "-p", "continuum-nav-sim", "--example", "rod_states"]
    out = subprocess.run(cmd, input=json.dumps(payload), capture_output=True, text=True, cwd=ROOT, check=True, env=os.environ)
    return json.loads(out.stdout)


def elastica_state(robot, q: np.ndarray, elements: int, settle: float, gravity: bool) -> dict:
    """The PyElastica rod held at the command q, settled; plus how far it still moved in the
    last 0.5 s (the settling check)."""
    params = PlantParams(**{**PLANT, "elements_per_segment": elements, "gravity": gravity, "settle_time": settle - 0.5})
    t0 = time.perf_counter()
    plant = CosseratPlant(robot, params, q0=q)
    before = plant.tips()
    plant.advance(0.5)
    sig = np.asarray(robot.backbone_sigmas(20))
    return {"tips": plant.tips(), "points": plant.backbone(sig), "q": plant.q_measured(), "tensions": plant.tensions(),
            "moved": float(np.abs(plant.tips() - before).max()), "wall_s": time.perf_counter() - t0}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--elements", type=int, nargs="+", default=[10, 20], help="PyElastica elements per segment")
    ap.add_argument("--settle", type=float, default=3.0, help="time the rod is held before readout [s]")
    ap.add_argument("--out", default=str(ROOT / "docs" / "physics" / "rod_checks.json"))
    args = ap.parse_args()
    robot = cn.Robot.uniform(segments=3, length=0.1, tendon_offset=0.01, radius=0.012)
    seg_len = float(robot.segments[0]["length"])
    rows = []
    cases = [(name, q, True) for name, q in STATES.items()] + [("spatial, gravity off", STATES["spatial"], False)]
    for gravity in (True, False):
        names = [c for c in cases if c[2] is gravity]
        rust = rust_states(robot, PLANT, [c[1] for c in names], gravity)
        for (name, q, _), r in zip(names, rust):
            for m in args.elements:
                e = elastica_state(robot, np.asarray(q), m, args.settle, gravity)
                tip = np.linalg.norm(np.asarray(r["tips"]) - e["tips"], axis=1)
                body = np.linalg.norm(np.asarray(r["points"]) - e["points"], axis=1)
                row = {"state": name, "gravity": gravity, "elements": m, "command": q,
                       "tip_gap_max_mm": 1e3 * float(tip.max()), "body_gap_max_mm": 1e3 * float(body.max()),
                       "body_gap_pct_of_segment": 100.0 * float(body.max()) / seg_len,
                       "q_gap_max_um": 1e6 * float(np.abs(np.asarray(r["q"]) - e["q"]).max()),
                       "tension_rust": r["tensions"], "tension_elastica": e["tensions"].tolist(),
                       "tip_rust": r["tips"][-1], "tip_elastica": e["tips"][-1].tolist(),
                       "elastica_moved_last_0.5s_um": 1e6 * e["moved"], "elastica_wall_s": e["wall_s"]}
                rows.append(row)
                print(f"{name:24s} M={m:3d}: body gap max {row['body_gap_max_mm']:.3f} mm "
                      f"({row['body_gap_pct_of_segment']:.2f} % of L), tip gap {row['tip_gap_max_mm']:.3f} mm, "
                      f"q gap {row['q_gap_max_um']:.1f} um, max tension rust {max(r['tensions']):.2f} N / "
                      f"elastica {e['tensions'].max():.2f} N, still moving {row['elastica_moved_last_0.5s_um']:.2f} um",
                      flush=True)
    Path(args.out).write_text(json.dumps({"plant": PLANT, "settle_s": args.settle, "rows": rows}, indent=1) + "\n")
    print("worst body gap per element count:",
          {m: round(max(r["body_gap_pct_of_segment"] for r in rows if r["elements"] == m), 3) for m in args.elements}, "% of L")


if __name__ == "__main__":
    main()
