"""Sweep throughput of the benchmark runner: cases per second with 1 and 2 (or more) workers.

    python benches/bench_sweep.py --family static-clutter --n 40 --workers 1,2
    python benches/bench_sweep.py --family all --n 10 --methods magnetic --scheduler tcp://127.0.0.1:8786

Generates the cases once (not timed), then runs the same sweep with each worker count and prints
a table: executor, journal (with --journal each worker count also runs with the sweep journal),
workers, cases, runs (case x method), wall time [s], cases/s, runs/s, mean
us/tick, and whether the rows (without timing columns) match the first sweep.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import tempfile
import time
from pathlib import Path


def main(argv: list[str] | None = None) -> int:
    from continuum_nav import bench
    from continuum_nav.bench.cli import parse_families, parse_methods
    from continuum_nav.bench.journal import Journal
    from continuum_nav.bench.runner import timed_run, without_timing

    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--family", default="static-clutter", help="family, comma list or 'all'")
    p.add_argument("--n", type=int, default=40, help="cases per family")
    p.add_argument("--methods", default="electric,magnetic")
    p.add_argument("--workers", default="1,2", help="comma-separated worker counts")
    p.add_argument("--scheduler", default=None, help="also time a Dask scheduler at this address")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--duration", type=float, default=None, help="override each case's simulated time [s]")
    p.add_argument("--journal", action="store_true", help="also time each worker count with the sweep journal (rows.jsonl in a temporary folder)")
    a = p.parse_args(argv)

    try:
        families = parse_families(a.family)
        methods = parse_methods(a.methods)
        worker_counts = [int(w) for w in a.workers.split(",") if w.strip()]
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2

    t0 = time.perf_counter()
    cases = [c for f in families for c in bench.generate(f, a.n, a.seed, duration=a.duration)]
    gen_s = time.perf_counter() - t0
    print(
        f"{len(cases)} cases ({','.join(families)}, seed {a.seed}) x {len(methods)} methods; "
        f"generated in {gen_s:.2f} s; {os.cpu_count()} CPUs, Python {platform.python_version()}"
    )

    runs = [(w, None, j) for w in worker_counts for j in ((False, True) if a.journal else (False,))]
    runs += [(None, a.scheduler, False)] if a.scheduler else []
    header = f"{'executor':<13} {'journal':>7} {'workers':>7} {'cases':>6} {'runs':>6} {'wall [s]':>9} {'cases/s':>8} {'runs/s':>8} {'us/tick':>8}  same rows"
    print(header)
    print("-" * len(header))
    reference = None
    for workers, scheduler, journaled in runs:
        with tempfile.TemporaryDirectory() as tmp:
            journal = Journal(Path(tmp) / "rows.jsonl", {"bench_sweep": True}, len(cases) * len(methods)) if journaled else None
            rows, info = timed_run(cases, methods, workers=workers or 1, scheduler=scheduler, progress=False, journal=journal)
            if journal is not None:
                journal.close()
        plain = without_timing(rows)
        same = "-" if reference is None else ("yes" if plain == reference else "NO")
        reference = plain if reference is None else reference
        us = [r["us_per_tick"] for r in rows if r["us_per_tick"] is not None]
        errors = sum(r["error"] is not None for r in rows)
        print(
            f"{info['executor']:<13} {('yes' if journaled else 'no'):>7} {str(info['workers'] or '-'):>7} {info['cases']:>6} {info['runs']:>6} "
            f"{info['wall_s']:>9.2f} {info['cases_per_s']:>8.2f} {info['runs_per_s']:>8.2f} "
            f"{(sum(us) / len(us) if us else float('nan')):>8.1f}  {same}" + (f"  ({errors} errors)" if errors else "")
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
