"""The safety table: the default navigator on the safety families (a sphere driven into the still
body within the stated speed bound, sensed as whole spheres, as surface points, as noisy spheres
and through a depth camera; :mod:`continuum_nav.bench.intruders`), beside the same cases with a
static world asserted (``[tracker] speed_bound = 0``: unknown velocities count as zero, the
behaviour before obstacle velocities carried their error) and without avoidance. Writes the block
between ``<!-- safety-table -->`` and ``<!-- /safety-table -->`` in docs/safety.md.

    python benches/safety_table.py --n 100 --seed 0 --workers 2     # docs/safety.md
    python benches/safety_table.py --n 4 --dry                      # print only

Per family, variant and n cases: collisions k/n, runs in which the safety filter reported rows it
could not hold (``infeasible_ticks`` > 0) k/n, the worst and the median of the runs' least
clearance [mm]. Runs go through :func:`continuum_nav.bench.table_runs.run_variant` (process pool,
retries, ``--journal DIR`` / ``--resume``).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- safety-table -->", "<!-- /safety-table -->"

#: (label, tracker table overrides, method).
VARIANTS: tuple[tuple[str, dict[str, Any], str], ...] = (
    ("default", {}, "guarded"),
    ("static world asserted (speed_bound 0)", {"speed_bound": 0.0}, "guarded"),
    ("no avoidance", {}, "none"),
)


def run_one(case: dict[str, Any], method: str) -> dict[str, Any]:
    """One run -> a row (never raises: an error is a row with ``error`` set)."""
    import continuum_nav as cn

    row: dict[str, Any] = {"case": case["name"], "method": method, "family": case["name"].rsplit("-", 2)[0],
                           "variant": case.get("description", ""), "error": None, "collided": None,
                           "min_clearance": None, "infeasible": None}
    try:
        m = cn.simulate(cn.Scenario.from_dict(case), method=method).metrics
        row.update(collided=bool(m["collided"]), min_clearance=float(m["min_clearance"]), infeasible=int(m["infeasible_ticks"]) > 0)
    except Exception as e:  # noqa: BLE001 - a failed run is a row, never dropped
        row["error"] = f"{type(e).__name__}: {e}"
    return row


def _median(xs: list[float]) -> float:
    k = len(xs) // 2
    return xs[k] if len(xs) % 2 else 0.5 * (xs[k - 1] + xs[k])


def table(rows: list[dict[str, Any]], n: int, families: tuple[str, ...]) -> str:
    lines = ["| family | variant | collisions | runs with infeasible rows | worst clearance [mm] | median clearance [mm] | errors |",
             "|---|---|---|---|---|---|---|"]
    for fam in families:
        for label, _, method in VARIANTS:
            got = [r for r in rows if r["family"] == fam and r["label"] == label]
            clear = sorted(1e3 * r["min_clearance"] for r in got if r["min_clearance"] is not None)
            worst = f"{clear[0]:.1f}" if clear else "-"
            median = f"{_median(clear):.1f}" if clear else "-"
            coll = sum(bool(r["collided"]) for r in got)
            inf = sum(bool(r["infeasible"]) for r in got)
            errs = sum(r["error"] is not None for r in got)
            lines.append(f"| `{fam}` | {label} | {coll}/{n} | {inf}/{n} | {worst} | {median} | {errs}/{n} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=100, help="cases per family")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--dry", action="store_true", help="print the block only")
    ap.add_argument("--journal", type=Path, default=None, metavar="DIR", help="journal every run into DIR/<variant>.jsonl")
    ap.add_argument("--resume", action="store_true", help="with --journal: keep the finished runs of the journals, run the rest")
    a = ap.parse_args(argv)
    from continuum_nav.bench.blocks import page_paths, write_block
    from continuum_nav.bench.intruders import INTRUDER_FAMILIES, generate_intruders
    from continuum_nav.bench.table_runs import run_variant

    cases = [c for fam in INTRUDER_FAMILIES for c in generate_intruders(fam, a.n, a.seed)]
    t0 = time.perf_counter()
    rows: list[dict[str, Any]] = []
    for k, (label, tracker, method) in enumerate(VARIANTS):
        variant = [{**c, "tracker": {**c.get("tracker", {}), **tracker}} for c in cases]
        got, _ = run_variant(f"safety-{k}", variant, [method], workers=a.workers, fn=run_one, journal_dir=a.journal, resume=a.resume)
        rows += [{**r, "label": label} for r in got]
    wall = time.perf_counter() - t0
    head = (f"Safety families, {a.n} cases each (seed {a.seed}; spheres of 8-20 mm at 5-50 mm/s, the default speed bound 50 mm/s). "
            f"Generated by `python benches/safety_table.py --n {a.n} --seed {a.seed} --workers {a.workers}` "
            f"({wall:.0f} s on a shared 2-core VM).")
    text = head + "\n\n" + table(rows, a.n, INTRUDER_FAMILIES)
    print(text)
    if not a.dry:
        for path in page_paths("safety-table", ROOT):
            write_block(path, text, BEGIN, END)
            print(f"wrote {path.relative_to(ROOT)}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
