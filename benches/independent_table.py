"""The independent table (issue #23): the default navigator and the chapter methods as published on
the independent families (:mod:`continuum_nav.bench.independent`: random robots of 2-6 segments,
spheres near the way, clouds, spheres near the base, goals near the tendon limits, 60 s holds with
passing spheres), beside no avoidance, every case judged by the feasibility oracle (:mod:`continuum_nav.bench.oracle`).
Writes the block between ``<!-- independent-table -->`` and ``<!-- /independent-table -->`` in
docs/benchmark.md.

    python benches/independent_table.py --n 100 --workers 2      # docs/benchmark.md
    python benches/independent_table.py --n 3 --dry               # print only

The seed defaults to :data:`continuum_nav.bench.independent.TABLE_SEED` (777001), which no test and
no tuning run uses. Per family and method: n cases, the oracle's verdicts (judged, and found
feasible: the planner's own success, the anchor; moving worlds are not judged), successes among
all cases and among the planner-feasible ones, collisions, and how the misses split (not reached;
reached but not held at the end; errors). Runs go through
:func:`continuum_nav.bench.table_runs.run_variant` (process pool, retries, ``--journal DIR`` /
``--resume``); the oracle runs on a process pool of the same size.
"""

from __future__ import annotations

import sys
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- independent-table -->", "<!-- /independent-table -->"

#: (label, navigator table of every case). The default navigator, the chapter's methods as
#: published (as benches/bench_tables.py runs them), and no avoidance (the straight way's outcome:
#: where it succeeds, going straight to the goal was collision-free).
VARIANTS: tuple[tuple[str, dict[str, Any]], ...] = (
    ("guarded", {"method": "guarded"}),
    ("electric (published)", {"method": "electric", "profile": "published"}),
    ("magnetic (published)", {"method": "magnetic", "profile": "published"}),
    ("none (no avoidance)", {"method": "none"}),
)
#: The bar of issue #23 for the default navigator on every family, among planner-feasible cases.
BAR = 0.98


def judge(task: tuple[dict[str, Any], float]) -> tuple[str, Any, str, Any]:
    """(case name, verdict, reason, verdict as sensed) of one case: the last judged against what
    the obstacle sensor reports where it reports sampled points
    (:func:`continuum_nav.bench.oracle.sensed_spheres`), else the verdict itself. Never raises: an
    error is a verdict of None."""
    from continuum_nav.bench import oracle

    case, budget = task
    try:
        v = oracle.verdict(case, budget=budget)
        sensed = oracle.verdict(case, budget=budget, world="sensed")["feasible"] if oracle.sensed_spheres(case) is not None else v["feasible"]
        return case["name"], v["feasible"], v["reason"], sensed
    except Exception as e:  # noqa: BLE001 - a failed judgement is a row
        return case["name"], None, f"error: {type(e).__name__}: {e}", None


def _frac(k: int, n: int) -> str:
    return f"{k}/{n}" if n else "-"


def table(rows: list[dict[str, Any]], verdicts: dict[str, tuple[Any, str, Any]], families: tuple[str, ...]) -> tuple[str, list[str]]:
    """(the markdown table, the families on which the default navigator meets :data:`BAR` among
    the planner-feasible cases, judged with the true spheres). ``verdicts``: case name -> (verdict,
    reason, verdict as sensed)."""
    head = ["family", "method", "cases", "oracle judged", "planner feasible (anchor)", "success, all", "success, feasible",
            "collisions", "not reached", "reached, not held", "errors", "feasible as sensed", "success, feasible as sensed"]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    met: list[str] = []
    for fam in (*families, "all"):
        for label, _ in VARIANTS:
            got = [r for r in rows if r["label"] == label and (fam == "all" or r["family"] == fam)]
            judged = [r for r in got if verdicts[r["case"]][0] is not None]
            feasible = [r for r in judged if verdicts[r["case"]][0]]
            as_sensed = [r for r in judged if verdicts[r["case"]][2]]
            ok_s = sum(bool(r["success"]) for r in as_sensed)
            ok = sum(bool(r["success"]) for r in got)
            ok_f = sum(bool(r["success"]) for r in feasible)
            coll = sum(bool(r["collided"]) for r in got)
            errors = sum(r["error"] is not None for r in got)
            missed = sum(r["error"] is None and not r["reached"] for r in got)
            unheld = sum(r["error"] is None and bool(r["reached"]) and not r["held"] for r in got)
            judged_cell = str(len(judged)) if judged else "not judged"
            feasible_cell = _frac(len(feasible), len(judged)) if judged else "not judged"
            ok_f_cell = _frac(ok_f, len(feasible)) if judged else "not judged"
            name = "all" if fam == "all" else f"`{fam}`"
            lines.append(f"| {name} | {label} | {len(got)} | {judged_cell} | {feasible_cell} | {_frac(ok, len(got))} | {ok_f_cell} | "
                         f"{_frac(coll, len(got))} | {_frac(missed, len(got))} | {_frac(unheld, len(got))} | {_frac(errors, len(got))} | "
                         f"{_frac(len(as_sensed), len(judged)) if judged else 'not judged'} | {_frac(ok_s, len(as_sensed)) if judged else 'not judged'} |")
            if label == "guarded" and fam != "all" and judged and coll == 0 and ok_f >= BAR * len(feasible):
                met.append(fam)
    return "\n".join(lines) + "\n", met


def arguments():
    """The command line (:func:`~continuum_nav.bench.table_runs.table_arguments`, the seed
    defaulting to the table's own, plus ``--budget``)."""
    from continuum_nav.bench.independent import TABLE_SEED
    from continuum_nav.bench.table_runs import table_arguments

    ap = table_arguments(__doc__.split("\n\n")[0], 100, "cases per family", workers=2)
    ap.set_defaults(seed=TABLE_SEED)
    ap.add_argument("--budget", type=float, default=1.0, help="oracle planning time per goal [s]")
    return ap


def main(argv: list[str] | None = None) -> int:
    from continuum_nav.bench.independent import INDEPENDENT_FAMILIES

    a = arguments().parse_args(argv)
    from continuum_nav.bench import generate
    from continuum_nav.bench.blocks import publish
    from continuum_nav.bench.table_runs import run_variant

    t0 = time.perf_counter()
    cases = [c for fam in INDEPENDENT_FAMILIES for c in generate(fam, a.n, a.seed)]
    t_gen = time.perf_counter() - t0
    rows: list[dict[str, Any]] = []
    t0 = time.perf_counter()
    for label, navigator in VARIANTS:
        variant = [{**c, "navigator": dict(navigator)} for c in cases]
        got, _ = run_variant(label, variant, [navigator["method"]], workers=a.workers, journal_dir=a.journal, resume=a.resume,
                             progress=not a.dry)
        rows += [{**r, "label": label} for r in got]
    t_runs = time.perf_counter() - t0
    t0 = time.perf_counter()
    with Pool(a.workers) as pool:
        verdicts = {name: (v, why, sensed) for name, v, why, sensed in pool.imap(judge, [(c, a.budget) for c in cases], chunksize=4)}
    t_oracle = time.perf_counter() - t0
    body, met = table(rows, verdicts, INDEPENDENT_FAMILIES)
    judged = [f for f in INDEPENDENT_FAMILIES if any(verdicts[c["name"]][0] is not None for c in cases if c["name"].startswith(f + "-"))]
    not_found = sorted(name for name, (v, _, _) in verdicts.items() if v is False)
    errors = sorted(name for name, (v, why, _) in verdicts.items() if v is None and why.startswith("error"))
    text = (
        f"{a.n} cases per family at seed {a.seed} ({len(cases)} cases, {len(rows)} runs), generated by "
        f"`python benches/independent_table.py --n {a.n} --seed {a.seed} --budget {a.budget:g} --workers {a.workers}` "
        f"(generation {t_gen:.0f} s, runs {t_runs:.0f} s, oracle {t_oracle:.0f} s on a shared 2-core VM). "
        f"The oracle: {a.budget:g} s of RRT-Connect per goal, clearance >= 4 mm; moving worlds are not judged; "
        f"'as sensed': cases sensed as sampled points judged a second time against those points grown by the navigator's "
        f"unseen-surface bound (`continuum_nav.bench.oracle.sensed_spheres`), other cases as with the true spheres. "
        f"The default navigator (`guarded`) reaches and holds >= {100 * BAR:.0f} % of the planner-feasible cases with 0 collisions on "
        f"{len(met)} of the {len(judged)} judged families{' (' + ', '.join(f'`{f}`' for f in met) + ')' if met else ''}. "
        f"Not found by the oracle: {len(not_found)} case(s){': ' + ', '.join(f'`{c}`' for c in not_found[:12]) if not_found else ''}"
        f"{' ...' if len(not_found) > 12 else ''}"
        f"{'; oracle errors: ' + ', '.join(f'`{c}`' for c in errors) if errors else ''}.\n\n" + body
    )
    publish("independent-table", text, BEGIN, END, ROOT, dry=a.dry)
    return 0


if __name__ == "__main__":
    sys.exit(main())
