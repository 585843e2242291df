"""The rod table: the default navigator and estimator on the chapter's six benchmark families and
the chapter's five scenarios, on the quasi-static Cosserat rod (``[plant] model =
"cosserat-static"``) beside the same cases on the constant-curvature plant, and optionally on the
dynamic PyElastica rod for a subset (issue 24). Writes the block of docs/physics.md between
``<!-- rod-table -->`` and ``<!-- /rod-table -->``.

    python benches/rod_table.py --n 170 --workers 2                 # docs/physics.md
    python benches/rod_table.py --n 10 --workers 2 --dry            # print only
    python benches/rod_table.py --n 170 --dynamic 17 --workers 2    # with 17 cases per family on PyElastica

Per family and plant: collisions k/n, goals reached k/n, reached and held k/n (the Rust metrics'
``success``: every goal reached, the last held to the end, no collision), the estimator's tip
RMSE (median, p90, worst) [mm], the worst least clearance [mm], and the median plant and
controller (estimator + navigator) cost per tick [us]. Per chapter scenario: goals reached, held,
collided, tip RMSE. The cases run as shipped (:func:`continuum_nav.bench.rod.as_shipped`) through
the benchmark's runner (:func:`continuum_nav.bench.table_runs.run_variant`: process pool,
retries, ``--journal DIR`` / ``--resume``) with :func:`continuum_nav.bench.rod.rod_row`.
"""

from __future__ import annotations

import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- rod-table -->", "<!-- /rod-table -->"
FAST = ("constant-curvature", "cosserat-static")


def _q(values: list[float], p: float) -> float:
    """The p-quantile (nearest rank) of a non-empty list."""
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(p * (len(s) - 1))))]


def _mm(v: float | None) -> str:
    return "-" if v is None else f"{1000 * v:.2f}"


def _us(values: list[float]) -> str:
    return f"{statistics.median(values):.0f}" if values else "-"


def family_table(rows: list[dict[str, Any]], families: list[str], plants: tuple[str, ...]) -> str:
    """One line per (family, plant) that has rows, then the totals per plant."""
    lines = [
        "| family | plant | n | collisions | goals reached | reached and held | tip RMSE median / p90 / worst [mm] | worst clearance [mm] | plant [us/tick] | controller [us/tick] |",
        "|---|---|--:|--:|--:|--:|--:|--:|--:|--:|",
    ]

    def line(label: str, plant: str, rs: list[dict[str, Any]]) -> str:
        ok = [r for r in rs if r["error"] is None]
        n = len(rs)
        errors = n - len(ok)
        rmse = [r["tip_rmse"] for r in ok if r["tip_rmse"] is not None]
        clear = [r["min_clearance"] for r in ok if r["min_clearance"] is not None]
        err = f" ({errors} errors)" if errors else ""
        tip = f"{_mm(_q(rmse, 0.5))} / {_mm(_q(rmse, 0.9))} / {_mm(max(rmse))}" if rmse else "-"
        return (
            f"| {label} | {plant} | {n}{err} | {sum(r['collided'] for r in ok)}/{n} | {sum(r['reached'] for r in ok)}/{n} | "
            f"{sum(r['success'] for r in ok)}/{n} | {tip} | {_mm(min(clear)) if clear else '-'} | "
            f"{_us([r['plant_us_per_tick'] for r in ok if r['plant_us_per_tick'] is not None])} | "
            f"{_us([r['us_per_tick'] for r in ok if r['us_per_tick'] is not None])} |"
        )

    for f in families:
        for p in plants:
            rs = [r for r in rows if r["family"] == f and r["method"] == p]
            if rs:
                lines.append(line(f, p, rs))
    for p in plants:
        rs = [r for r in rows if r["method"] == p and r["family"] in families]
        if rs:
            lines.append(line("**all**", p, rs))
    return "\n".join(lines)


def chapter_table(rows: list[dict[str, Any]], plants: tuple[str, ...]) -> str:
    """One line per chapter scenario and plant."""
    lines = ["| scenario | plant | goals reached | held | collided | tip RMSE [mm] | least clearance [mm] |", "|---|---|--:|--:|--:|--:|--:|"]
    for r in sorted(rows, key=lambda r: (r["case"], plants.index(r["method"]))):
        if r["error"] is not None:
            lines.append(f"| {r['case']} | {r['method']} | error: {r['error']} | | | | |")
            continue
        lines.append(
            f"| {r['case']} | {r['method']} | {r['goals_reached']}/{r['position_goals']} | {'yes' if r['held'] else 'no'} | "
            f"{'yes' if r['collided'] else 'no'} | {_mm(r['tip_rmse'])} | {_mm(r['min_clearance'])} |"
        )
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    from continuum_nav.bench.blocks import publish
    from continuum_nav.bench.registry import generate, names
    from continuum_nav.bench.rod import as_shipped, chapter_cases, rod_row
    from continuum_nav.bench.table_runs import run_variant, table_arguments

    ap = table_arguments(__doc__.split("\n\n")[0], 10, "cases per family", workers=2)
    ap.add_argument("--dynamic", type=int, default=0, metavar="K", help="also run the first K cases of each family on the PyElastica rod")
    ap.add_argument("--no-chapter", dest="chapter", action="store_false", help="leave out the chapter's five scenarios")
    a = ap.parse_args(argv)
    families = list(names("chapter"))
    cases = [as_shipped(c) for f in families for c in generate(f, a.n, a.seed)]
    t0 = time.perf_counter()
    rows, _ = run_variant(f"rod-{a.n}-{a.seed}", cases, FAST, workers=a.workers, fn=rod_row, journal_dir=a.journal, resume=a.resume, progress=True)
    chapter_rows: list[dict[str, Any]] = []
    if a.chapter:
        chapter_rows, _ = run_variant("rod-chapter", chapter_cases(ROOT), FAST, workers=a.workers, fn=rod_row, journal_dir=a.journal, resume=a.resume)
    dyn_rows: list[dict[str, Any]] = []
    dyn_seconds = 0.0
    if a.dynamic > 0:
        subset = [c for f in families for c in [c for c in cases if c["name"].startswith(f + "-")][: a.dynamic]]
        t1 = time.perf_counter()
        dyn_rows, _ = run_variant(f"rod-dynamic-{a.dynamic}-{a.seed}", subset, ["cosserat"], workers=a.workers, fn=rod_row,
                                  journal_dir=a.journal, resume=a.resume, progress=True)
        dyn_seconds = time.perf_counter() - t1
        names_dyn = {c["name"] for c in subset}
        dyn_rows += [r for r in rows if r["case"] in names_dyn]  # the same cases on the fast plants beside them
    total = time.perf_counter() - t0
    parts = [
        f"Default navigator (guarded, safe mode on) and estimator (default process noise), the cases as generated "
        f"otherwise (`[plant]` defaults: E = 2 MPa, tendons 5e4 N/m up to 50 N, gravity on); {a.n} cases per family, "
        f"seed {a.seed}, {len(cases)} cases on each plant. Generated by `python benches/rod_table.py --n {a.n}"
        f"{f' --dynamic {a.dynamic}' if a.dynamic else ''} --workers {a.workers}` ({total:.0f} s on a 2-core VM shared "
        f"with other jobs; the per-tick costs are medians over the runs, on that loaded machine).",
        family_table(rows, families, FAST),
    ]
    if dyn_rows:
        parts += [
            f"The first {a.dynamic} cases of each family on the dynamic PyElastica rod beside the same cases above "
            f"({dyn_seconds:.0f} s):",
            family_table(dyn_rows, families, ("constant-curvature", "cosserat-static", "cosserat")),
        ]
    if chapter_rows:
        parts += ["The chapter's five scenarios (`scenarios/paper-fig11-*.toml`, navigator and estimator tables removed):", chapter_table(chapter_rows, FAST)]
    body = "\n\n".join(parts) + "\n"
    print(f"{len(rows) + len(dyn_rows) + len(chapter_rows)} runs in {total:.0f} s", file=sys.stderr)
    publish("rod-table", body, BEGIN, END, ROOT, dry=a.dry)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
