"""Regenerates the benchmark tables of docs/benchmark.md: every chapter method as published and with this
project's additions (and the null-space priority), beside the no-avoidance baseline, on the same
seeded cases, with exact counts.

    python benches/bench_tables.py --n 200 --workers 2            # writes docs/bench/ and the page's block
    python benches/bench_tables.py --n 2 --out /tmp/b --no-readme  # a small run (the tests' format check)
    python benches/bench_tables.py --suite hard --n 1112 --rerun guarded  # one method again, the rest kept

``--rerun METHODS`` runs only those methods' variants (after a change that cannot touch the others, e.g. a
default of the guarded navigator) and keeps every other row of OUT/cases.parquet; the earlier run must have
the same families, n and seed (read from OUT/summary.json), and the throughput is then that of the rerun.

Writes into --out: cases.parquet (one row per case, method and profile), summary.json, summary.md
and the two plots; unless --no-page it replaces the block of docs/benchmark.md between
``<!-- bench-table:begin -->`` and ``<!-- bench-table:end -->`` by
:func:`continuum_nav.bench.summary.readme_block` of that summary.json
(:func:`continuum_nav.bench.blocks.write_block`). The runs go through the benchmark's runner
(:func:`continuum_nav.bench.table_runs.run_variant`: process pool, retries, and with
``--journal DIR`` a journal per variant that ``--resume`` continues).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import pyarrow.parquet as pq
from continuum_nav.bench import FAMILIES, HARD_FAMILIES, generate
from continuum_nav.bench.blocks import page_paths, write_block
from continuum_nav.bench.summary import readme_block, write_outputs
from continuum_nav.bench.table_runs import run_variant

ROOT = Path(__file__).resolve().parents[1]

#: (profile label, navigator overrides, methods). "none" has no repulsion, so no profile.
VARIANTS: tuple[tuple[str, dict[str, Any], tuple[str, ...]], ...] = (
    ("-", {}, ("none",)),
    ("project", {"profile": "project"}, ("guarded",)),
    ("published", {"profile": "published"}, ("electric", "magnetic")),
    ("project", {"profile": "project"}, ("electric", "magnetic")),
    ("project, nullspace", {"profile": "project", "priority": "nullspace"}, ("electric", "magnetic")),
)

#: The hard families: the default navigator beside both profiles of the chapter methods.
HARD_VARIANTS: tuple[tuple[str, dict[str, Any], tuple[str, ...]], ...] = (
    ("project", {"profile": "project"}, ("guarded",)),
    ("published", {"profile": "published"}, ("electric", "magnetic")),
    ("project", {"profile": "project"}, ("electric", "magnetic")),
)

#: suite -> (families, variants, default output folder, block markers (docs/benchmark.md))
SUITES = {
    "chapter": (FAMILIES, VARIANTS, "bench", ("<!-- bench-table:begin -->", "<!-- bench-table:end -->")),
    "hard": (HARD_FAMILIES, HARD_VARIANTS, "bench-hard", ("<!-- hard-table:begin -->", "<!-- hard-table:end -->")),
}

BEGIN, END = SUITES["chapter"][3]


def run(
    n: int,
    workers: int,
    seed: int = 0,
    families: tuple[str, ...] = FAMILIES,
    progress: bool = True,
    variants=VARIANTS,
    journal_dir: Path | None = None,
    resume: bool = False,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """All rows (tagged with their ``profile``) and the summed throughput."""
    cases = [c for f in families for c in generate(f, n, seed)]
    rows: list[dict[str, Any]] = []
    wall, runs = 0.0, 0
    for label, overrides, methods in variants:
        for method in methods:
            # The method goes into the case too: a profile is validated with the case's method.
            variant = [{**c, "navigator": {**c.get("navigator", {}), **overrides, "method": method}} for c in cases]
            got, info = run_variant(f"{label}-{method}", variant, [method], workers=workers, progress=progress,
                                    journal_dir=journal_dir, resume=resume)
            for r in got:
                r["profile"] = label
            rows += got
            wall += info["wall_s"]
            runs += info["runs"]
    throughput = {"cases": len(cases), "runs": runs, "wall_s": wall, "cases_per_s": len(cases) / wall, "runs_per_s": runs / wall,
                  "workers": workers, "executor": "in-process" if workers <= 1 else "process-pool"}
    return rows, throughput


def _kept_rows(out: Path, meta: dict[str, Any], methods: set[str]) -> tuple[list[dict[str, Any]], str]:
    """The rows of ``out``'s earlier run that ``--rerun`` keeps (every method not in ``methods``), and
    when that run was made; refused when it was a run of other families, n or seed."""
    summary = out / "summary.json"
    if not summary.is_file() or not (out / "cases.parquet").is_file():
        raise SystemExit(f"--rerun: {out} holds no earlier run (summary.json and cases.parquet) to keep rows from")
    doc = json.loads(summary.read_text())
    before = doc.get("meta", {})
    for key in ("families", "n", "seed"):
        if before.get(key) != meta[key]:
            raise SystemExit(f"--rerun: the earlier run in {out} has {key} = {before.get(key)!r}, this one {meta[key]!r}")
    rows = [r for r in pq.read_table(out / "cases.parquet").to_pylist() if r["method"] not in methods]
    return rows, str(doc.get("generated", "?"))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="cases per family")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--suite", choices=sorted(SUITES), default="chapter", help="chapter families, or the hard families with the default navigator")
    ap.add_argument("--out", type=Path, default=None, help="output folder (default docs/bench or docs/bench-hard)")
    ap.add_argument("--no-page", "--no-readme", dest="page", action="store_false", help="leave docs/benchmark.md alone")
    ap.add_argument("--from-json", action="store_true", help="no sweep: rewrite the page's block from OUT/summary.json")
    ap.add_argument("--journal", type=Path, default=None, metavar="DIR", help="journal every run into DIR/<variant>.jsonl")
    ap.add_argument("--resume", action="store_true", help="with --journal: keep the finished runs of the journals, run the rest")
    ap.add_argument("--rerun", default=None, metavar="METHODS",
                    help="comma-separated methods: run only their variants, keep the other rows of OUT/cases.parquet (same families, n, seed)")
    a = ap.parse_args(argv)
    families, variants, folder, (begin, end) = SUITES[a.suite]
    order = {(label, m): k for k, (label, _, ms) in enumerate(variants) for m in ms}
    a.out = a.out if a.out is not None else ROOT / "docs" / folder
    meta = {"families": ",".join(families), "n": a.n, "seed": a.seed, "script": f"benches/bench_tables.py --suite {a.suite}"}
    kept: list[dict[str, Any]] = []
    if a.rerun is not None and not a.from_json:
        methods = {m.strip() for m in a.rerun.split(",") if m.strip()}
        known = {m for _, _, ms in variants for m in ms}
        if not methods or not methods <= known:
            ap.error(f"--rerun: expected a comma-separated subset of {sorted(known)}, got {a.rerun!r}")
        kept, earlier = _kept_rows(a.out, meta, methods)
        variants = tuple((label, o, tuple(m for m in ms if m in methods)) for label, o, ms in variants if any(m in methods for m in ms))
        meta["rerun"] = f"{','.join(sorted(methods))} (the other methods' rows from the run of {earlier})"
    if not a.from_json:
        rows, throughput = run(a.n, a.workers, a.seed, families=families, variants=variants, journal_dir=a.journal, resume=a.resume)
        # The variants' order of a whole run (the tables list them in first-seen order).
        rows = sorted(kept + rows, key=lambda r: order[(r["profile"], r["method"])])
        write_outputs(rows, a.out, throughput=throughput, meta=meta)
        print(f"{throughput['runs']} runs in {throughput['wall_s']:.1f} s; wrote {a.out}", file=sys.stderr)
    doc = json.loads((a.out / "summary.json").read_text())
    if a.page:
        name = begin.removeprefix("<!-- ").split(":")[0]
        for path in page_paths(name, ROOT):
            write_block(path, readme_block(doc), begin, end)
    print(readme_block(doc))


if __name__ == "__main__":
    main()
