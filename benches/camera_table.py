"""The depth-camera table: the default navigator on the ``depth-camera`` family (obstacles seen
only through the simulated depth camera, occlusion included), beside the same cases with the
whole-sphere obstacle sensor (every sphere within range seen whole) and without avoidance. Writes
the block between ``<!-- camera-table -->`` and ``<!-- /camera-table -->`` in
docs/point-clouds.md.

    python benches/camera_table.py --n 40 --workers 2          # docs/point-clouds.md
    python benches/camera_table.py --n 4 --dry                 # print only
    python benches/camera_table.py --n 20 --seed 7 --family camera-hidden --with-map --dry   # + the camera map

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
#: item 7), "spheres" the case with the camera removed, "map" the case with the camera map on
#: (``--with-map``; :data:`MAP_VARIANT`), "nomap" the case with the map off (a family that
#: generates its cases with the map on, ``camera-two``, then uses its first camera only).
VARIANTS: tuple[tuple[str, str, str], ...] = (
    ("depth camera", "camera", "guarded"),
    ("depth camera, unseen side bounded", "bounded", "guarded"),
    ("whole spheres", "spheres", "guarded"),
    ("depth camera", "camera", "none"),
)

MAP_VARIANT: tuple[str, str, str] = ("depth camera + map", "map", "guarded")


def variant_case(case: dict[str, Any], sensor: str) -> dict[str, Any]:
    """The case as ``sensor`` sees it (see :data:`VARIANTS`)."""
    from continuum_nav.bench.camera import with_map, without_camera
    from continuum_nav.bench.sampling import RADIUS_RANGE

    if sensor == "spheres":
        return without_camera(case)
    if sensor == "map":
        return with_map(case, True)
    if sensor == "nomap":
        return with_map(case, False)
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


def run_all(cases: list[dict[str, Any]], workers: int, journal_dir: Path | None = None, resume: bool = False,
            variants: tuple[tuple[str, str, str], ...] = VARIANTS) -> list[dict[str, Any]]:
    """Every variant's rows, in ``variants`` order (each variant's sorted by case)."""
    from continuum_nav.bench.table_runs import run_variant

    rows: list[dict[str, Any]] = []
    for label, sensor, method in variants:
        variant = [variant_case(c, sensor) for c in cases]
        got, _ = run_variant(f"{label}-{method}", variant, [method], workers=workers, journal_dir=journal_dir, resume=resume)
        rows += [table_row(r, sensor) for r in got]
    return rows


def counts(rows: list[dict[str, Any]], sensor: str, method: str) -> dict[str, Any]:
    """The counts of one variant's rows (``sensor`` and ``method``): successes, collisions,
    errors, and the runs' least clearances sorted [mm] (runs that gave one)."""
    got = [r for r in rows if r["sensor"] == sensor and r["method"] == method]
    return {"successes": sum(bool(r["success"]) for r in got), "collisions": sum(bool(r["collided"]) for r in got),
            "errors": sum(r["error"] is not None for r in got),
            "clearances_mm": sorted(1e3 * r["min_clearance"] for r in got if r["min_clearance"] is not None)}


def table(rows: list[dict[str, Any]], n: int, variants: tuple[tuple[str, str, str], ...] = VARIANTS) -> str:
    """The markdown table, one line per variant in ``variants`` order."""
    lines = ["| obstacle sensor | navigator | successes | collisions | worst clearance [mm] | median clearance [mm] | errors |",
             "|---|---|---|---|---|---|---|"]
    for label, sensor, method in variants:
        c = counts(rows, sensor, method)
        clear = c["clearances_mm"]
        worst = f"{clear[0]:.1f}" if clear else "-"
        median = f"{clear[len(clear) // 2] if len(clear) % 2 else 0.5 * (clear[len(clear) // 2 - 1] + clear[len(clear) // 2]):.1f}" if clear else "-"
        lines.append(f"| {label} | {method} | {c['successes']}/{n} | {c['collisions']}/{n} | {worst} | {median} | {c['errors']}/{n} |")
    return "\n".join(lines) + "\n"


def block(rows: list[dict[str, Any]], n: int, seed: int, workers: int, wall: float,
          family: str = "depth-camera", variants: tuple[tuple[str, str, str], ...] = VARIANTS) -> str:
    """The generated block (without the markers) of ``family``'s cases."""
    from continuum_nav.bench.camera import CAMERA

    cam = f"{CAMERA['width']}x{CAMERA['height']} rays, {CAMERA['horizontal_fov']:g} rad field of view, {1e3 * CAMERA['noise']:g} mm range noise, {100 * CAMERA['dropout']:g} % dropout"
    extra = "" if family == "depth-camera" else f" --family {family}"
    extra += " --with-map" if MAP_VARIANT in variants else ""
    head = (f"`{family}` family, {n} cases (seed {seed}), camera {cam}; the same cases with the camera's unseen side "
            f"bounded (`depth_bound` 80 mm, the largest sphere's diameter), with the whole-sphere sensor and without avoidance. Generated by `python benches/camera_table.py --n {n} --seed {seed} --workers {workers}{extra}` "
            f"({wall:.0f} s on a shared 2-core VM).")
    return head + "\n\n" + table(rows, n, variants)


def main(argv: list[str] | None = None) -> int:
    from continuum_nav.bench.table_runs import table_arguments

    ap = table_arguments(__doc__.split("\n\n")[0], 40, "cases", workers=1)
    ap.add_argument("--family", default="depth-camera", help="camera family (continuum_nav.bench.camera.CAMERA_FAMILIES)")
    ap.add_argument("--with-map", action="store_true", help="add the camera-map variant (sensor.map.enabled = true)")
    a = ap.parse_args(argv)
    from continuum_nav.bench import generate
    from continuum_nav.bench.blocks import publish

    cases = generate(a.family, a.n, a.seed)
    variants = (MAP_VARIANT, *VARIANTS) if a.with_map else VARIANTS
    t0 = time.perf_counter()
    rows = run_all(cases, a.workers, a.journal, a.resume, variants)
    text = block(rows, a.n, a.seed, a.workers, time.perf_counter() - t0, a.family, variants)
    committed = a.family == "depth-camera" and not a.with_map
    if not a.dry and not committed:
        print("not written: the committed block is the depth-camera family without the map (drop --family/--with-map)", file=sys.stderr)
    publish("camera-table", text, BEGIN, END, ROOT, dry=a.dry or not committed)
    return 0


if __name__ == "__main__":
    sys.exit(main())
