"""The runs of a table script (benches/*_table.py): one variant of a table at a time, on the
benchmark's runner (:func:`continuum_nav.bench.runner.run_cases`: its process pool, retries and,
with a folder, a journal per variant that ``resume`` continues).

A variant is a list of cases run with some methods by one row function; its journal is
``FOLDER/<label>.jsonl`` (the label made file-safe), headed by what identifies the variant: the
label, the methods and a digest of the case dicts, so that a journal of other cases is refused.
"""

from __future__ import annotations

import hashlib
import json
import re
from collections.abc import Sequence
from contextlib import nullcontext
from pathlib import Path
from typing import Any

from .journal import Journal
from .pool import RunFn
from .runner import timed_run

__all__ = ["journal_path", "run_variant"]


def journal_path(folder: str | Path, label: str) -> Path:
    """``folder/<label>.jsonl`` with the label lower-cased, anything but letters and digits a dash."""
    slug = re.sub(r"[^a-z0-9]+", "-", label.lower()).strip("-") or "variant"
    return Path(folder) / f"{slug}.jsonl"


def _sweep(label: str, cases: Sequence[dict[str, Any]], methods: Sequence[str]) -> dict[str, Any]:
    digest = hashlib.sha256(json.dumps(list(cases), sort_keys=True).encode("utf-8")).hexdigest()[:16]
    return {"table": label, "methods": list(methods), "cases": len(cases), "digest": digest}


def run_variant(
    label: str,
    cases: Sequence[dict[str, Any]],
    methods: Sequence[str],
    *,
    workers: int = 1,
    fn: RunFn | None = None,
    journal_dir: str | Path | None = None,
    resume: bool = False,
    retries: int = 1,
    progress: bool = False,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Runs every case with every method through ``fn`` (see :func:`runner.run_cases`).

    Args:
        label: the variant's name (its journal's file name).
        cases: plain scenario dicts.
        methods: method names (each task's second argument of ``fn``).
        workers: local worker processes (1: in this process).
        fn: the row function, a top-level ``fn(case, method) -> row`` that never raises
            (None: :func:`runner.run_case`).
        journal_dir: write the journal there (None: no journal).
        resume: keep the rows of an existing journal of the same variant and run the rest.
        retries: how often a run that ended in an error is run again.
        progress: show a progress bar on stderr.

    Returns:
        (rows sorted by (case, method), throughput) as :func:`runner.timed_run` gives them.

    Raises:
        JournalError: ``resume`` over a journal of another variant, or a fresh start over an
            unfinished one.
    """
    methods = list(methods)
    journal = (
        Journal(journal_path(journal_dir, label), _sweep(label, cases, methods), len(cases) * len(methods), resume=resume)
        if journal_dir is not None
        else None
    )
    with journal if journal is not None else nullcontext():
        return timed_run(list(cases), methods, workers=workers, progress=progress, journal=journal, retries=retries, fn=fn)


def table_arguments(description: str, n: int, n_help: str = "cases", workers: int = 1):
    """The command line every table script takes: ``--n``, ``--seed``, ``--workers``, ``--dry``,
    ``--journal DIR`` and ``--resume`` (an :class:`argparse.ArgumentParser`, more may be added)."""
    import argparse

    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--n", type=int, default=n, help=n_help)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=workers)
    ap.add_argument("--dry", action="store_true", help="print the block only, write nothing")
    ap.add_argument("--journal", type=Path, default=None, metavar="DIR", help="journal every run into DIR/<variant>.jsonl")
    ap.add_argument("--resume", action="store_true", help="with --journal: keep the finished runs of the journals, run the rest")
    return ap
