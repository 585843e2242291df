"""Benchmark suite: seeded scenario families, a parallel runner and summaries.

>>> from continuum_nav import bench
>>> cases = bench.generate("static-clutter", n=10, seed=0)       # plain scenario dicts
>>> rows = bench.run_cases(cases, ["electric", "magnetic"], workers=2)
>>> bench.write_outputs(rows, "continuum-nav-out/bench")          # parquet, md, json, png

Runs go through a local process pool (``workers``) or Dask distributed (``scheduler``) and give the
same rows either way (apart from :data:`TIMING_COLUMNS`).
"""

# Importing the family modules registers their families (registry.py).
from .camera import CAMERA_FAMILIES
from .intruders import INTRUDER_FAMILIES
from .independent import INDEPENDENT_FAMILIES
from .families import FAMILIES, Case, GenerationError, generate_cases, make_case
from .faults import FAULT_FAMILIES
from .hard import HARD_FAMILIES
from .registry import family_of, generate, names
from .runner import (
    METHODS,
    ROW_COLUMNS,
    TIMING_COLUMNS,
    run_case,
    run_cases,
    sort_rows,
    timed_run,
    without_timing,
)
from .summary import SUMMARY_COLUMNS, markdown_table, summarize, write_outputs

#: Every family: the chapter's six, the hard ones, the faults family, the depth camera's, the safety
#: families, then the independent ones.
ALL_FAMILIES: tuple[str, ...] = names()

__all__ = [
    "ALL_FAMILIES",
    "CAMERA_FAMILIES",
    "FAMILIES",
    "FAULT_FAMILIES",
    "HARD_FAMILIES",
    "INDEPENDENT_FAMILIES",
    "INTRUDER_FAMILIES",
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
