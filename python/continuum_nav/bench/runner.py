"""Runs benchmark cases through ``continuum_nav.simulate`` on a local process pool or Dask.

A task is plain data: ``(case dict, method)``. The worker parses the dict with
``Scenario.from_dict``, simulates with the case's own seed and returns one flat row
(:data:`ROW_COLUMNS`). A case that raises is recorded with its error, never dropped; a failed run
(an error, or a worker that died running it: :mod:`continuum_nav.bench.pool`) is run once more
before its error stands, and a journal (:mod:`continuum_nav.bench.journal`) keeps every finished
run on disk as it completes. Rows come back
sorted by (case, method), so the same cases and methods give the same rows whatever the executor
(apart from the timing columns, :data:`TIMING_COLUMNS`).
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

from .. import _core, simulation
from .._core import Scenario
from ..console import progress_bar
from .journal import Journal
from .pool import RunFn, run_pool
from .registry import family_of

#: Navigation methods the core knows.
METHODS: tuple[str, ...] = tuple(_core.METHODS)

#: The columns of a row, in order. Units: clearances, lengths and errors in m, times in s,
#: us_per_tick in microseconds per tick (estimator + navigator), wall_s in s (whole simulate call).
ROW_COLUMNS: tuple[str, ...] = (
    "family",
    "case",
    "method",
    "seed",
    "success",
    "reached",
    "held",
    "collided",
    "min_clearance",
    "clearance_p5",
    "clearance_p50",
    "time_to_goal",
    "path_length",
    "max_length_change",
    "mean_length_change",
    "final_tip_error",
    "ticks",
    "us_per_tick",
    "wall_s",
    "attempts",
    "error",
)

#: Columns that depend on the machine and load, excluded from equality checks.
TIMING_COLUMNS: tuple[str, ...] = ("us_per_tick", "wall_s")
#: Columns that depend on how the sweep went (timing, and how often a run was tried).
VOLATILE_COLUMNS: tuple[str, ...] = (*TIMING_COLUMNS, "attempts")


def _float(v: Any) -> float | None:
    if v is None:
        return None
    return float(v)


def _percentile(values, q: float) -> float | None:
    """q-th percentile of a (T,) clearance series [m]; +inf stays +inf (no obstacles)."""
    if values.size == 0:
        return None
    with np.errstate(invalid="ignore"):  # interpolating between inf values gives nan
        v = float(np.percentile(values, q))
    return float("inf") if math.isnan(v) else v


def _row(case: dict[str, Any], method: str) -> dict[str, Any]:
    row: dict[str, Any] = {c: None for c in ROW_COLUMNS}
    row["family"] = family_of(case) if isinstance(case, dict) else "custom"
    row["case"] = str(case.get("name", "")) if isinstance(case, dict) else repr(case)
    row["method"] = str(method)
    seed = case.get("seed", 0) if isinstance(case, dict) else 0
    row["seed"] = int(seed) if isinstance(seed, (int, float)) else None
    row["success"] = False
    return row


def run_case(case: dict[str, Any], method: str) -> dict[str, Any]:
    """Simulates one case with one method; never raises.

    Args:
        case: a plain scenario dict (see :mod:`continuum_nav.bench.families`).
        method: "guarded", "electric", "magnetic" or "none".

    Returns:
        a flat row (:data:`ROW_COLUMNS`): success = reached, held (the tip within the tolerance at
        the end of the run) and not collided; min_clearance and the
        clearance percentiles p5/p50 of the per-tick clearance [m] (inf without obstacles);
        time_to_goal [s] (None when not reached); path_length [m]; max/mean_length_change [m];
        final_tip_error [m]; us_per_tick [us]; error None or "ExceptionType: message" (then the
        metric columns are None and success is False).
    """
    row = _row(case, method)
    t0 = time.perf_counter()
    try:
        scenario = Scenario.from_dict(case)
        res = simulation.simulate(scenario, method=method, seed=row["seed"] if row["seed"] is not None else 0, record=False)
        m = res.metrics
        clearance = np.asarray(res.clearance, dtype=float)
        # One definition of reached / held / success: the Rust metrics'.
        row.update(
            success=bool(m["success"]),
            reached=bool(m["reached"]),
            held=bool(m["held"]),
            collided=bool(m["collided"]),
            min_clearance=_float(m["min_clearance"]),
            clearance_p5=_percentile(clearance, 5),
            clearance_p50=_percentile(clearance, 50),
            time_to_goal=_float(m.get("time_to_goal")),
            path_length=_float(m.get("path_length")),
            max_length_change=_float(m.get("max_length_change")),
            mean_length_change=_float(m.get("mean_length_change")),
            final_tip_error=_float(m.get("final_tip_error")),
            ticks=int(m["ticks"]) if m.get("ticks") is not None else int(clearance.size),
            us_per_tick=_float(m.get("us_per_tick")),
        )
    except BaseException as e:  # noqa: BLE001 - a failing case is a result, not a crash
        if isinstance(e, (KeyboardInterrupt, SystemExit)):
            raise
        row.update({k: None for k in ROW_COLUMNS if k not in ("family", "case", "method", "seed")})
        row["success"] = False
        row["error"] = f"{type(e).__name__}: {e}"
    row["wall_s"] = time.perf_counter() - t0
    return row


def _error_row(case: dict[str, Any], method: str, exc: BaseException) -> dict[str, Any]:
    """A row for a task whose worker failed outside run_case (a killed process, a lost worker)."""
    row = _row(case, method)
    row["error"] = f"{type(exc).__name__}: {exc}"
    return row


def sort_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows sorted by (case, method) (stable)."""
    return sorted(rows, key=lambda r: (str(r["case"]), str(r["method"])))


def without_timing(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """Copies of rows without :data:`VOLATILE_COLUMNS` (for comparing runs)."""
    return [{k: v for k, v in r.items() if k not in VOLATILE_COLUMNS} for r in rows]


class WorkerLost(RuntimeError):
    """The worker process running a case died (killed, out of memory, a crash in native code)."""


Task = tuple[dict[str, Any], str]


def _task_key(task: Task) -> tuple[str, str]:
    case, method = task
    return (str(case.get("name", "")) if isinstance(case, dict) else repr(case), str(method))


@contextmanager
def _dask_client(scheduler: Any) -> Iterator[Any]:
    """A dask.distributed Client for an address, a Client (used as is) or a cluster object."""
    from distributed import Client

    if isinstance(scheduler, Client):
        yield scheduler
        return
    client = Client(scheduler)  # an address "tcp://HOST:PORT" or a cluster object (LocalCluster, ...)
    try:
        yield client
    finally:
        client.close()


def _run_dask(tasks: list[Task], todo: list[int], scheduler: Any, on_row, on_lost, fn: RunFn) -> None:
    from distributed import as_completed as dask_as_completed

    with _dask_client(scheduler) as client:
        while todo:
            # pure=False: a retry must run again, not return the cached failure
            futures = {client.submit(fn, tasks[k][0], tasks[k][1], pure=False): k for k in todo}
            todo = []
            for fut in dask_as_completed(list(futures)):
                k = futures[fut]
                try:
                    row = fut.result()
                except Exception as e:  # the worker was lost, or the task could not be deserialised
                    again = on_lost(k, f"{type(e).__name__}: {e}")
                else:
                    again = on_row(k, row)
                if again:
                    todo.append(k)


def make_tasks(cases: Sequence[dict[str, Any]], methods: Sequence[str]) -> list[Task]:
    """Every (case, method) pair, case-major."""
    return [(case, m) for case in cases for m in methods]


def run_cases(
    cases: Sequence[dict[str, Any]],
    methods: Sequence[str] | str = ("electric", "magnetic"),
    workers: int = 1,
    scheduler: Any = None,
    progress: bool = True,
    *,
    journal: Journal | None = None,
    retries: int = 1,
    fn: RunFn | None = None,
) -> list[dict[str, Any]]:
    """Simulates every case with every method.

    Args:
        cases: plain scenario dicts (e.g. from :func:`continuum_nav.bench.generate`).
        methods: method names, or one comma-separated string.
        workers: local worker processes; 1 runs in this process. Ignored with ``scheduler``.
        scheduler: None for the local pool, or Dask distributed: a scheduler address
            "tcp://HOST:PORT", a ``distributed.Client`` (left open) or a cluster object such as
            ``LocalCluster`` (a client is opened on it and closed afterwards).
        progress: show a rich progress bar on stderr.
        journal: append every finished run to it as it completes (see
            :mod:`continuum_nav.bench.journal`); runs it kept from a resumed sweep are not run again.
        retries: how often a failed run (an error row, or a worker that died running it) is run
            again before its error row stands; the ``attempts`` column counts the runs.
        fn: what runs one task, ``fn(case, method) -> row``: :func:`run_case` (None, the default) or
            another top-level (picklable) function that never raises and returns a row with at
            least ``case``, ``method`` and ``error`` (a table script's own columns).

    Returns:
        one row per (case, method) (see :func:`run_case`), sorted by (case, method).

    Raises:
        KeyboardInterrupt: interrupted (SIGINT, or SIGTERM via the CLI's handler); the workers
            are stopped and every finished run is already in the journal.
    """
    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    if int(retries) < 0:
        raise ValueError(f"retries: expected a non-negative integer, got {retries}")
    fn = fn if fn is not None else run_case  # looked up now: a patched run_case is the one that runs
    tasks = make_tasks(list(cases), list(methods))
    done: dict[int, dict[str, Any]] = {}
    if journal is not None:
        for k, task in enumerate(tasks):
            row = journal.kept.get(_task_key(task))
            if row is not None:
                done[k] = row
    todo = [k for k in range(len(tasks)) if k not in done]
    attempts = [0] * len(tasks)
    if scheduler is not None:
        where = scheduler if isinstance(scheduler, str) else type(scheduler).__name__
        label = f"bench (dask {where})"
    else:
        label = f"bench ({workers} worker{'s' if workers != 1 else ''})"
    with progress_bar(len(tasks), label, progress) as advance:
        if done:
            advance(len(done), False)

        def on_row(k: int, row: dict[str, Any]) -> bool:
            attempts[k] += 1
            row["attempts"] = attempts[k]
            if journal is not None:
                journal.append(row)
            if row.get("error") and attempts[k] <= retries:
                return True
            done[k] = row
            advance(1, row.get("error") is not None)
            return False

        def on_lost(k: int, reason: str) -> bool:
            return on_row(k, _error_row(tasks[k][0], tasks[k][1], WorkerLost(reason)))

        if scheduler is not None:
            _run_dask(tasks, todo, scheduler, on_row, on_lost, fn)
        elif int(workers) <= 1:
            queue = list(todo)
            while queue:
                k = queue.pop(0)
                if on_row(k, fn(*tasks[k])):
                    queue.append(k)
        else:
            run_pool(tasks, todo, fn, int(workers), on_row, on_lost)
    return sort_rows(done.values())


def timed_run(
    cases: Sequence[dict[str, Any]],
    methods: Sequence[str] | str = ("electric", "magnetic"),
    workers: int = 1,
    scheduler: Any = None,
    progress: bool = True,
    **kwargs: Any,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """:func:`run_cases` (``kwargs``: journal, retries) plus a throughput record.

    Returns:
        (rows, throughput) with throughput keys: cases, runs (case x method), wall_s,
        cases_per_s, runs_per_s, workers, executor ("in-process", "process-pool" or "dask").
    """
    t0 = time.perf_counter()
    rows = run_cases(cases, methods, workers=workers, scheduler=scheduler, progress=progress, **kwargs)
    wall = time.perf_counter() - t0
    executor = "dask" if scheduler is not None else ("in-process" if int(workers) <= 1 else "process-pool")
    journal = kwargs.get("journal")
    kept = len(journal.kept) if journal is not None else 0
    ran = len(rows) - kept
    n_cases = len({r["case"] for r in rows})
    ran_cases = n_cases * ran / len(rows) if rows else 0
    info = {
        "cases": n_cases,
        "runs": len(rows),
        "kept": kept,  # runs taken from a resumed journal (not run, not in the rates below)
        "wall_s": wall,
        "cases_per_s": ran_cases / wall if wall > 0 else None,
        "runs_per_s": ran / wall if wall > 0 else None,
        "workers": None if scheduler is not None else int(workers),
        "executor": executor,
        "scheduler": scheduler if isinstance(scheduler, str) else (type(scheduler).__name__ if scheduler is not None else None),
    }
    return rows, info
