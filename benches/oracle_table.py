"""The feasibility table: the benchmark's committed cases (docs/bench/cases.parquet and
docs/bench-hard/cases.parquet) judged by the feasibility oracle (:mod:`continuum_nav.bench.oracle`,
OMPL RRT-Connect in tendon space, the Rust clearance as validity checker), and each method's
successes among all judged cases beside those among the planner-feasible ones. Writes the block
between ``<!-- oracle-table -->`` and ``<!-- /oracle-table -->`` in docs/benchmark.md.

    python benches/oracle_table.py --per-family 50 --budget 1 --workers 2    # docs/benchmark.md
    python benches/oracle_table.py --per-family 2 --dry                     # print only

The first ``--per-family`` cases of each family (by case id) are judged; moving worlds are not
(the planner is static), so the dynamic families are left out. The navigator's rows are the
committed ones (the benchmark's runs), not rerun here.
"""

from __future__ import annotations

import argparse
import sys
import time
from multiprocessing import Pool
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
BEGIN, END = "<!-- oracle-table -->", "<!-- /oracle-table -->"
TABLES = ("docs/bench/cases.parquet", "docs/bench-hard/cases.parquet")


def judge(task: tuple[str, float]) -> tuple[str, Any, str, Any]:
    """(case id, verdict, reason, verdict as sensed) of one case; the last is None unless the
    case's sensor reports sampled points (:func:`continuum_nav.bench.oracle.sensed_spheres`).
    Never raises: an error is a verdict of None."""
    from continuum_nav.bench import oracle
    from continuum_nav.bench.case_ids import case_scenario

    case_id, budget = task
    try:
        case = case_scenario(case_id)
        v = oracle.verdict(case, budget=budget)
        sensed = oracle.verdict(case, budget=budget, world="sensed")["feasible"] if oracle.sensed_spheres(case) is not None else None
        return case_id, v["feasible"], v["reason"], sensed
    except Exception as e:  # noqa: BLE001 - a failed judgement is a row
        return case_id, None, f"error: {type(e).__name__}: {e}", None


def sensed_table(picked: dict[str, list[str]], verdicts: dict[str, tuple[Any, str, Any]], by: dict[tuple[str, str], dict[str, Any]],
                 methods: list[str]) -> str:
    """The families whose sensor reports sampled points: feasible with the true spheres beside
    feasible as sensed, and each method's successes among the latter ("" when there are none)."""
    head = ["family", "judged", "feasible (true spheres)", "feasible as sensed"] + [f"{m}: feasible as sensed" for m in methods]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for f, cases in picked.items():
        sensed = [c for c in cases if verdicts[c][0] is not None and verdicts[c][2] is not None]
        if not sensed:
            continue
        feasible = [c for c in sensed if verdicts[c][0]]
        as_sensed = [c for c in sensed if verdicts[c][2]]
        cells = [f"`{f}`", str(len(sensed)), f"{len(feasible)}/{len(sensed)}", f"{len(as_sensed)}/{len(sensed)}"]
        for m in methods:
            ran = [c for c in as_sensed if (c, m) in by]
            cells.append(f"{sum(bool(by[(c, m)]['success']) for c in ran)}/{len(ran)}" if ran else "-")
        lines.append("| " + " | ".join(cells) + " |")
    if len(lines) == 2:
        return ""
    return ("\n\nFamilies sensed as sampled surface points, judged a second time as sensed (each sample point grown by the "
            "navigator's unseen-surface bound, spacing / sqrt(3); `continuum_nav.bench.oracle.sensed_spheres`): a case "
            "feasible with the true spheres but not as sensed cannot be finished by a navigator that keeps its margin from "
            "what that sensor shows.\n\n" + "\n".join(lines))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--per-family", type=int, default=50)
    ap.add_argument("--budget", type=float, default=1.0, help="planning time per goal [s]")
    ap.add_argument("--workers", type=int, default=1)
    ap.add_argument("--dry", action="store_true", help="print the block only")
    a = ap.parse_args(argv)
    import pyarrow.parquet as pq
    from continuum_nav.bench.blocks import publish

    rows = [r for t in TABLES for r in pq.read_table(ROOT / t).to_pylist()]
    # one column per method and profile (the chapter table runs the chapter methods as published and with the project's additions)
    for r in rows:
        profile = r.get("profile") or "-"
        r["method"] = r["method"] if profile in ("-", "project") and r["method"] in ("none", "guarded") else f"{r['method']} ({profile})"
    families = list(dict.fromkeys(r["family"] for r in rows))
    methods = list(dict.fromkeys(r["method"] for r in rows))
    picked: dict[str, list[str]] = {f: sorted({r["case"] for r in rows if r["family"] == f})[: a.per_family] for f in families}
    tasks = [(c, a.budget) for f in families for c in picked[f]]
    t0 = time.perf_counter()
    with Pool(a.workers) as pool:
        verdicts = {c: (v, why, sensed) for c, v, why, sensed in pool.imap(judge, tasks, chunksize=4)}
    wall = time.perf_counter() - t0
    by = {(r["case"], r["method"]): r for r in rows}
    head = ["family", "judged", "planner feasible"] + [f"{m}: all / feasible" for m in methods]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    totals = {m: [0, 0, 0, 0] for m in methods}
    judged_all = feasible_all = 0
    for f in families:
        judged = [c for c in picked[f] if verdicts[c][0] is not None]
        if not judged:
            continue
        feasible = [c for c in judged if verdicts[c][0]]
        judged_all += len(judged)
        feasible_all += len(feasible)
        cells = [f"`{f}`", str(len(judged)), f"{len(feasible)}/{len(judged)}"]
        for m in methods:
            ran = [c for c in judged if (c, m) in by]
            ran_f = [c for c in feasible if (c, m) in by]
            if not ran:
                cells.append("-")  # the method was not run on this family
                continue
            ok_all = sum(bool(by[(c, m)]["success"]) for c in ran)
            ok_f = sum(bool(by[(c, m)]["success"]) for c in ran_f)
            t = totals[m]
            t[0] += ok_all
            t[1] += len(ran)
            t[2] += ok_f
            t[3] += len(ran_f)
            cells.append(f"{ok_all}/{len(ran)} / {ok_f}/{len(ran_f)}")
        lines.append("| " + " | ".join(cells) + " |")
    cells = ["all", str(judged_all), f"{feasible_all}/{judged_all}"] + [f"{t[0]}/{t[1]} / {t[2]}/{t[3]}" for t in totals.values()]
    lines.append("| " + " | ".join(cells) + " |")
    not_found = sorted(c for c, (v, _, _) in verdicts.items() if v is False)
    text = (f"The first {a.per_family} committed cases of each static family, judged by the oracle ({a.budget:g} s of "
            f"RRT-Connect per goal, clearance >= 4 mm); successes of each method over all judged cases and over the "
            f"planner-feasible ones. Generated by `python benches/oracle_table.py --per-family {a.per_family} "
            f"--budget {a.budget:g} --workers {a.workers}` ({wall:.0f} s on a shared 2-core VM). "
            f"Not found: {', '.join(f'`{c}`' for c in not_found) if not_found else 'none'}.\n\n" + "\n".join(lines)
            + sensed_table(picked, verdicts, by, methods) + "\n")
    publish("oracle-table", text, BEGIN, END, ROOT, dry=a.dry)
    return 0


if __name__ == "__main__":
    sys.exit(main())
