"""Regenerates the estimator table: acquisition of the multistage and the plain EKF from a straight
initial estimate over random bent poses and sensor seeds, held still and moving, with the outlier
gate as it is now, as it was before (``acquisition = "gated"``) and off.

    python benches/estimator_table.py              # docs/estimation/estimator_table.json and the docs/estimation.md block
    python benches/estimator_table.py --poses 20   # a quick look (the committed table: the defaults)

Each trial is ``MultistageEKF.trials`` (Rust, no per-tick Python): the robot of
``Robot.uniform()`` (tendon limits +-15 mm) at a pose drawn uniformly within +-14 mm per tendon
(still), or swinging every tendon by +-3 mm (period 4 s) about a pose within +-11 mm (moving),
1 mm tip noise, ``MultistageEKF(robot, dt=0.01, measurement_noise=1e-6)`` plus the variant's
settings, 1000 ticks (10 s). A trial fails when its worst tip is more than 5 mm off at the end.

The blocks lie between ``<!-- estimator-table:begin -->`` and ``<!-- estimator-table:end -->``;
tests/test_estimator_table.py checks that they equal :func:`markdown` of the committed JSON and
that a fresh run of the first trials gives its rows.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

import numpy as np

import continuum_nav as cn
from continuum_nav.bench.blocks import page_paths, write_block

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- estimator-table:begin -->", "<!-- estimator-table:end -->"
JSON = ROOT / "docs" / "estimation" / "estimator_table.json"
PAGE = ROOT / "docs" / "estimation.md"

DT, STEPS, NOISE, FAIL = 0.01, 1000, 1e-3, 5e-3
#: (name, tendon amplitude [m], largest |center| [m]): the truth stays within +-14 mm.
MOTIONS = [("still", 0.0, 0.014), ("moving", 0.003, 0.011)]
PERIOD = 4.0
ESTIMATORS = [("multistage", False), ("plain", True)]
#: (name, MultistageEKF keyword arguments).
GATES: list[tuple[str, dict[str, Any]]] = [
    ("gate on (default)", {}),
    ("gate on, as before", {"acquisition": "gated"}),
    ("gate off", {"acquisition": "gated", "outlier_gate": 0.0}),
]


def centers(motion: str, poses: int, seed: int = 0) -> np.ndarray:
    """The (poses, 9) tendon centers of one motion [m] (the same poses for every variant)."""
    name, _, reach = next(m for m in MOTIONS if m[0] == motion)
    return np.random.default_rng([seed, [m[0] for m in MOTIONS].index(name)]).uniform(-reach, reach, (poses, 9))


def trial_inputs(motion: str, poses: int, seeds: int) -> tuple[np.ndarray, list[int]]:
    """Every pose with every sensor seed: (poses * seeds, 9) centers and the seeds."""
    c = centers(motion, poses)
    rows = np.repeat(c, seeds, axis=0)
    ids = [1000 * s + i for i in range(poses) for s in range(seeds)]
    return rows, ids


def run_cell(motion: str, plain: bool, gate: dict[str, Any], poses: int, seeds: int, first: int | None = None) -> dict[str, list[int]]:
    """One variant over all trials (or the ``first`` ones): per trial the final worst tip error
    [um, rounded], the first step count at which it was ready (-1: never), and the lockout
    re-initialisations."""
    amp = next(m[1] for m in MOTIONS if m[0] == motion)
    rows, ids = trial_inputs(motion, poses, seeds)
    if first is not None:
        rows, ids = rows[:first], ids[:first]
    ekf = cn.MultistageEKF(cn.Robot.uniform(), dt=DT, measurement_noise=NOISE**2, all_segments=plain, **gate)
    r = ekf.trials(rows, ids, steps=STEPS, noise=NOISE, amplitude=amp, period=PERIOD)
    return {
        "tip_error_um": [round(1e6 * v) for v in r["final_tip_error"]],
        "ready_step": [int(v) for v in r["ready_step"]],
        "reinits": [int(v) for v in r["reinits"]],
    }


def collect(poses: int = 250, seeds: int = 2) -> dict[str, Any]:
    """All cells: ``{"poses", "seeds", "cells": [{motion, estimator, gate, rows}]}`` (JSON-ready)."""
    cells = []
    for motion, _, _ in MOTIONS:
        for est, plain in ESTIMATORS:
            for gname, gate in GATES:
                cells.append({"motion": motion, "estimator": est, "gate": gname, **run_cell(motion, plain, gate, poses, seeds)})
    return {"poses": poses, "seeds": seeds, "steps": STEPS, "dt": DT, "cells": cells}


def summary(cell: dict[str, Any]) -> dict[str, Any]:
    """Counts and the time-to-ready distribution [s] of one cell."""
    err = np.asarray(cell["tip_error_um"]) * 1e-6
    ready = np.asarray(cell["ready_step"])
    got = ready[ready >= 0] * DT
    q = (lambda p: float(np.percentile(got, p))) if got.size else (lambda p: None)
    return {
        "n": int(err.size),
        "failed": int((err > FAIL).sum()),
        "never_ready": int((ready < 0).sum()),
        "reinit_runs": int((np.asarray(cell["reinits"]) > 0).sum()),
        "worst": float(err.max()),
        "ready_median": q(50),
        "ready_p90": q(90),
        "ready_max": None if not got.size else float(got.max()),
    }


def _s(v: float | None) -> str:
    return "-" if v is None else f"{v:.2f}"


def table(data: dict[str, Any]) -> str:
    lines = [
        "| motion | estimator | gate | ends > 5 mm off | never ready | runs with a lockout | worst end error [mm] | ready median [s] | p90 [s] | max [s] |",
        "| --- | --- | --- | --: | --: | --: | --: | --: | --: | --: |",
    ]
    for c in data["cells"]:
        s = summary(c)
        lines.append(
            f"| {c['motion']} | {c['estimator']} | {c['gate']} | {s['failed']}/{s['n']} | {s['never_ready']}/{s['n']} "
            f"| {s['reinit_runs']}/{s['n']} | {1e3 * s['worst']:.1f} | {_s(s['ready_median'])} | {_s(s['ready_p90'])} | {_s(s['ready_max'])} |"
        )
    return "\n".join(lines) + "\n"


def findings(data: dict[str, Any]) -> list[str]:
    """The sentences the numbers support (derived, never typed)."""
    by = {(c["motion"], c["estimator"], c["gate"]): summary(c) for c in data["cells"]}
    motions = [m[0] for m in MOTIONS]
    now, before, off = (g[0] for g in GATES)

    def fails(est: str, gate: str) -> str:
        return ", ".join(f"{by[(m, est, gate)]['failed']}/{by[(m, est, gate)]['n']} {m}" for m in motions)

    gate_only = all(by[(m, e, off)]["failed"] == 0 for m in motions for e, _ in ESTIMATORS)
    out = [
        f"With the gate as before (every reading gated from the first tick, a lockout widening only P), "
        f"the multistage EKF ends more than 5 mm off on {fails('multistage', before)}, the plain one on "
        f"{fails('plain', before)}; with the gate off on {fails('multistage', off)} and {fails('plain', off)}."
        + (" The failures are the gate's: from a straight estimate both filters converge without it." if gate_only else ""),
        f"Now (a tip gated only once its segments are acquired, a lockout starting a fresh multistage pass): "
        f"multistage {fails('multistage', now)}, plain {fails('plain', now)}.",
    ]
    ms = [by[(m, "multistage", now)]["ready_median"] for m in motions]
    pl = [by[(m, "plain", now)]["ready_median"] for m in motions]
    if all(v is not None for v in ms + pl):
        faster = all(a < b for a, b in zip(ms, pl))
        out.append(
            "What the multistage rule buys is time: it is ready "
            + ("sooner" if faster else "not always sooner")
            + " (median "
            + ", ".join(f"{_s(a)} s against {_s(b)} s {m}" for a, b, m in zip(ms, pl, motions))
            + ")."
        )
    return out


def markdown(data: dict[str, Any]) -> str:
    """The block: the table and the sentences."""
    head = (
        f"Acquisition from a straight estimate (`benches/estimator_table.py`): {data['poses']} random bent poses x "
        f"{data['seeds']} sensor seeds per row, {data['steps']} ticks of {data['dt']} s, 1 mm tip noise; "
        "\"ready at\" counts the runs that became ready."
    )
    return "\n".join([head, "", table(data), *[f"- {s}" for s in findings(data)], ""])


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--poses", type=int, default=250, help="random poses per motion (default 250)")
    ap.add_argument("--seeds", type=int, default=2, help="sensor seeds per pose (default 2)")
    ap.add_argument("--out", type=Path, default=JSON, help="the JSON record")
    a = ap.parse_args(argv)
    for name in ("poses", "seeds"):
        if getattr(a, name) < 1:
            ap.error(f"--{name}: expected a positive count, got {getattr(a, name)}")
    data = collect(a.poses, a.seeds)
    a.out.parent.mkdir(parents=True, exist_ok=True)
    a.out.write_text(json.dumps({"script": "benches/estimator_table.py", **data}, separators=(",", ":")) + "\n")
    block = markdown(data)
    for page in page_paths("estimator-table", ROOT):
        write_block(page, block, BEGIN, END, append=True)
    print(block)


if __name__ == "__main__":
    main()
