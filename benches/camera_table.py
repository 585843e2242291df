"""The depth-camera table: the default navigator on the ``depth-camera`` family (obstacles seen
only through the simulated depth camera, occlusion included), beside the same cases with the
whole-sphere obstacle sensor (every sphere within range seen whole) and without avoidance. Writes
the block between ``<!-- camera-table -->`` and ``<!-- /camera-table -->`` in
docs/point-clouds.md.

    python benches/camera_table.py --n 40 --workers 2          # docs/point-clouds.md
    python benches/camera_table.py --n 4 --dry                 # print only

Per variant and n cases: successes k/n (goal reached and held, no collision, the bench's
definition), collisions k/n, the worst and the median of the runs' least clearance [mm]. The runs go
through the benchmark's runner (:func:`continuum_nav.bench.table_runs.run_variant`: process pool,
retries, ``--journal DIR`` / ``--resume``); the blocks are written by
:func:`continuum_nav.bench.blocks.write_block`.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- camera-table -->", "<!-- /camera-table -->"

#: (label, sensor, method); the sensor "camera" is the case as generated, "bounded" the camera
#: with its unseen side bounded (``depth_bound`` the largest sphere's diameter, docs/safety.md
#: item 7), "spheres" the case with the camera removed.
VARIANTS: tuple[tuple[str, str, str], ...] = (
    ("depth camera", "camera", "guarded"),
    ("depth camera, unseen side bounded", "bounded", "guarded"),
    ("whole spheres", "spheres", "guarded"),
    ("depth camera", "camera", "none"),
)


def variant_case(case: dict[str, Any], sensor: str) -> dict[str, Any]:
    """The case as ``sensor`` sees it (see :data:`VARIANTS`)."""
    from continuum_nav.bench.camera import without_camera
    from continuum_nav.bench.sampling import RADIUS_RANGE

    if sensor == "spheres":
        return without_camera(case)
    if sensor == "bounded":
        sensor_table = case["sensor"]
        return {**case, "sensor": {**sensor_table, "camera": {**sensor_table["camera"], "depth_bound": 2 * RADIUS_RANGE[1]}}}
    return case


def table_row(row: dict[str, Any], sensor: str) -> dict[str, Any]:
    """The table's row of a bench row (:func:`continuum_nav.bench.runner.run_case`) of ``sensor``."""
    return {"case": row["case"], "sensor": sensor, "method": row["method"], "success": bool(row["success"]),
            "collided": bool(row.get("collided")), "min_clearance": row.get("min_clearance"), "error": row.get("error")}


def run_one(task: tuple[dict[str, Any], str, str]) -> dict[str, Any]:
    """One run in this process -> a row (never raises: an error is a row with ``error`` set)."""
    from continuum_nav.bench.runner import run_case

    case, sensor, method = task
    return table_row(run_case(variant_case(case, sensor), method), sensor)


def run_all(cases: list[dict[str, Any]], workers: int, journal_dir: Path | None = None, resume: bool = False) -> list[dict[str, Any]]:
    """Every variant's rows, in :data:`VARIANTS` order (each variant's sorted by case)."""
    from continuum_nav.bench.table_runs import run_variant

    rows: list[dict[str, Any]] = []
    for label, sensor, method in VARIANTS:
        variant = [variant_case(c, sensor) for c in cases]
        got, _ = run_variant(f"{label}-{method}", variant, [method], workers=workers, journal_dir=journal_dir, resume=resume)
        rows += [table_row(r, sensor) for r in got]
    return rows


def table(rows: list[dict[str, Any]], n: int) -> str:
    """The markdown table, one line per variant in :data:`VARIANTS` order."""
    lines = ["| obstacle sensor | navigator | successes | collisions | worst clearance [mm] | median clearance [mm] | errors |",
             "|---|---|---|---|---|---|---|"]
    for label, sensor, method in VARIANTS:
        got = [r for r in rows if r["sensor"] == sensor and r["method"] == method]
        clear = sorted(1e3 * r["min_clearance"] for r in got if r["min_clearance"] is not None)
        worst = f"{clear[0]:.1f}" if clear else "-"
        median = f"{clear[len(clear) // 2] if len(clear) % 2 else 0.5 * (clear[len(clear) // 2 - 1] + clear[len(clear) // 2]):.1f}" if clear else "-"
        ok = sum(r["success"] for r in got)
        coll = sum(r["collided"] for r in got)
        errs = sum(r["error"] is not None for r in got)
        lines.append(f"| {label} | {method} | {ok}/{n} | {coll}/{n} | {worst} | {median} | {errs}/{n} |")
    return "\n".join(lines) + "\n"


def block(rows: list[dict[str, Any]], n: int, seed: int, workers: int, wall: float) -> str:
    """The generated block (without the markers)."""
    from continuum_nav.bench.camera import CAMERA

    cam = f"{CAMERA['width']}x{CAMERA['height']} rays, {CAMERA['horizontal_fov']:g} rad field of view, {1e3 * CAMERA['noise']:g} mm range noise, {100 * CAMERA['dropout']:g} % dropout"
    head = (f"`depth-camera` family, {n} cases (seed {seed}), camera {cam}; the same cases with the camera's unseen side "
            f"bounded (`depth_bound` 80 mm, the largest sphere's diameter), with the whole-sphere sensor and without avoidance. Generated by `python benches/camera_table.py --n {n} --seed {seed} --workers {workers}` "
            f"({wall:.0f} s on a shared 2-core VM).")
    return head + "\n\n" + table(rows, n)


def main(argv: list[str] | None = None) -> int:
    from continuum_nav.bench.table_runs import table_arguments

    ap = table_arguments(__doc__.split("\n\n")[0], 40, "cases", workers=1)
    a = ap.parse_args(argv)
    from continuum_nav.bench import generate
    from continuum_nav.bench.blocks import publish

    cases = generate("depth-camera", a.n, a.seed)
    t0 = time.perf_counter()
    rows = run_all(cases, a.workers, a.journal, a.resume)
    text = block(rows, a.n, a.seed, a.workers, time.perf_counter() - t0)
    publish("camera-table", text, BEGIN, END, ROOT, dry=a.dry)
    return 0


if __name__ == "__main__":
    sys.exit(main())
