"""Runs benchmark cases through ``continuum_nav.simulate`` on a local process pool or Dask.

A task is plain data: ``(case dict, method)``. The worker parses the dict with
``Scenario.from_dict``, simulates with the case's own seed and returns one flat row
(:data:`ROW_COLUMNS`). A case that raises is recorded with its error, never dropped. Rows come back
sorted by (case, method), so the same cases and methods give the same rows whatever the executor
(apart from the timing columns, :data:`TIMING_COLUMNS`).
"""

from __future__ import annotations

import math
import multiprocessing
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from typing import Any, Iterable, Iterator, Sequence

import numpy as np

from .. import _core, simulation
from .._core import Scenario
from ..console import progress_bar
from .families import family_of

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
    "error",
)

#: Columns that depend on the machine and load, excluded from equality checks.
TIMING_COLUMNS: tuple[str, ...] = ("us_per_tick", "wall_s")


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
        reached = bool(m["reached"])
        collided = bool(m["collided"])
        # Held: still within the tolerance at the end (runs stop `hold` seconds after reaching).
        held = reached and float(m["final_tip_error"]) < scenario.goal_tolerance
        row.update(
            success=reached and held and not collided,
            reached=reached,
            held=held,
            collided=collided,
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
    """Copies of rows without :data:`TIMING_COLUMNS` (for comparing runs)."""
    return [{k: v for k, v in r.items() if k not in TIMING_COLUMNS} for r in rows]


def _mp_context():
    """forkserver where available (safe with threads, cheap per worker), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


Task = tuple[dict[str, Any], str]


def _run_local(tasks: list[Task], workers: int, advance) -> list[dict[str, Any]]:
    if workers <= 1:
        done = []
        for case, method in tasks:
            row = run_case(case, method)
            advance(1, row["error"] is not None)
            done.append(row)
        return done
    rows: list[dict[str, Any] | None] = [None] * len(tasks)
    # Tasks go to the workers in chunks: one submission per case is mostly pickling and waking
    # the parent, which shares the cores with the workers.
    size = max(1, min(16, len(tasks) // (4 * workers)))
    chunks = [list(range(k, min(k + size, len(tasks)))) for k in range(0, len(tasks), size)]
    with ProcessPoolExecutor(max_workers=workers, mp_context=_mp_context()) as pool:
        futures = {pool.submit(_run_chunk, [tasks[k] for k in ks]): ks for ks in chunks}
        for fut in as_completed(futures):
            ks = futures[fut]
            try:
                got = fut.result()
            except Exception as e:  # a worker died (BrokenProcessPool, pickling, ...)
                got = [_error_row(tasks[k][0], tasks[k][1], e) for k in ks]
            for k, row in zip(ks, got):
                rows[k] = row
                advance(1, row["error"] is not None)
    return [r for r in rows if r is not None]


def _run_chunk(tasks: list[Task]) -> list[dict[str, Any]]:
    """:func:`run_case` for each task of a chunk (in a worker process)."""
    return [run_case(case, method) for case, method in tasks]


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


def _run_dask(tasks: list[Task], scheduler: Any, advance) -> list[dict[str, Any]]:
    from distributed import as_completed as dask_as_completed

    with _dask_client(scheduler) as client:
        cases = [c for c, _ in tasks]
        methods = [m for _, m in tasks]
        futures = client.map(run_case, cases, methods, pure=True)
        # pure=True gives identical tasks one key (and one future): fill every slot of a key
        slots: dict[Any, list[int]] = {}
        unique: dict[Any, Any] = {}
        for k, f in enumerate(futures):
            slots.setdefault(f.key, []).append(k)
            unique.setdefault(f.key, f)
        rows: list[dict[str, Any] | None] = [None] * len(tasks)
        for fut in dask_as_completed(list(unique.values())):
            ks = slots[fut.key]
            try:
                row = fut.result()
            except Exception as e:  # the worker was lost, or the task could not be deserialised
                row = _error_row(tasks[ks[0]][0], tasks[ks[0]][1], e)
            for k in ks:
                rows[k] = dict(row)
            advance(len(ks), row["error"] is not None)
    return [r for r in rows if r is not None]


def make_tasks(cases: Sequence[dict[str, Any]], methods: Sequence[str]) -> list[Task]:
    """Every (case, method) pair, case-major."""
    return [(case, m) for case in cases for m in methods]


def run_cases(
    cases: Sequence[dict[str, Any]],
    methods: Sequence[str] | str = ("electric", "magnetic"),
    workers: int = 1,
    scheduler: Any = None,
    progress: bool = True,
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

    Returns:
        one row per (case, method) (see :func:`run_case`), sorted by (case, method).
    """
    if isinstance(methods, str):
        methods = [m.strip() for m in methods.split(",") if m.strip()]
    methods = list(methods)
    tasks = make_tasks(list(cases), methods)
    if scheduler is not None:
        where = scheduler if isinstance(scheduler, str) else type(scheduler).__name__
        label = f"bench (dask {where})"
    else:
        label = f"bench ({workers} worker{'s' if workers != 1 else ''})"
    with progress_bar(len(tasks), label, progress) as advance:
        if scheduler is not None:
            rows = _run_dask(tasks, scheduler, advance)
        else:
            rows = _run_local(tasks, int(workers), advance)
    return sort_rows(rows)


def timed_run(
    cases: Sequence[dict[str, Any]],
    methods: Sequence[str] | str = ("electric", "magnetic"),
    workers: int = 1,
    scheduler: Any = None,
    progress: bool = True,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """:func:`run_cases` plus a throughput record.

    Returns:
        (rows, throughput) with throughput keys: cases, runs (case x method), wall_s,
        cases_per_s, runs_per_s, workers, executor ("in-process", "process-pool" or "dask").
    """
    t0 = time.perf_counter()
    rows = run_cases(cases, methods, workers=workers, scheduler=scheduler, progress=progress)
    wall = time.perf_counter() - t0
    executor = "dask" if scheduler is not None else ("in-process" if int(workers) <= 1 else "process-pool")
    n_cases = len({r["case"] for r in rows})
    info = {
        "cases": n_cases,
        "runs": len(rows),
        "wall_s": wall,
        "cases_per_s": n_cases / wall if wall > 0 else None,
        "runs_per_s": len(rows) / wall if wall > 0 else None,
        "workers": None if scheduler is not None else int(workers),
        "executor": executor,
        "scheduler": scheduler if isinstance(scheduler, str) else (type(scheduler).__name__ if scheduler is not None else None),
    }
    return rows, info
