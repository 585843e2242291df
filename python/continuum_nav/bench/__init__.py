"""Benchmark suite: seeded scenario families, a parallel runner and summaries.

>>> from continuum_nav import bench
>>> cases = bench.generate("static-clutter", n=10, seed=0)       # plain scenario dicts
>>> rows = bench.run_cases(cases, ["electric", "magnetic"], workers=2)
>>> bench.write_outputs(rows, "continuum-nav-out/bench")          # parquet, md, json, png

Runs go through a local process pool (``workers``) or Dask distributed (``scheduler``) and give the
same rows either way (apart from :data:`TIMING_COLUMNS`).
"""

from .families import ALL_FAMILIES, FAMILIES, HARD_FAMILIES, Case, GenerationError, family_of, generate, generate_cases, make_case
from .runner import METHODS, ROW_COLUMNS, TIMING_COLUMNS, run_case, run_cases, sort_rows, timed_run, without_timing
from .summary import SUMMARY_COLUMNS, markdown_table, summarize, write_outputs

__all__ = [
    "ALL_FAMILIES",
    "FAMILIES",
    "HARD_FAMILIES",
    "METHODS",
    "ROW_COLUMNS",
    "SUMMARY_COLUMNS",
    "TIMING_COLUMNS",
    "Case",
    "GenerationError",
    "family_of",
    "generate",
    "generate_cases",
    "make_case",
    "markdown_table",
    "run_case",
    "run_cases",
    "sort_rows",
    "summarize",
    "timed_run",
    "without_timing",
    "write_outputs",
]
