"""A process pool for benchmark runs that knows which case each worker is running.

``concurrent.futures.ProcessPoolExecutor`` turns one dead worker into a ``BrokenProcessPool``
for every pending task, so a killed worker used to fail hundreds of runs. Here each worker has its
own pipe: the parent hands it a chunk of tasks and it answers one row per task, in order. When a
worker dies, only the task it was running is charged with the failure (the rest of its chunk is
handed out again, uncharged) and a fresh worker takes its place; a per-worker pipe also means a
message cut short by the death can only corrupt that worker's channel.

Workers ignore SIGINT (a Ctrl-C in a terminal reaches the whole process group): the parent
decides, stops every worker and re-raises, so no worker outlives an interrupted sweep.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections import deque
from multiprocessing.connection import Connection, wait
from typing import Any, Callable, Sequence

#: How long to wait for a worker to leave after being asked to [s], before it is killed.
_JOIN_S = 5.0

Task = tuple[dict[str, Any], str]
#: ``fn(case, method) -> row``: a top-level (picklable) function that never raises for a bad case.
RunFn = Callable[[dict[str, Any], str], dict[str, Any]]
#: ``on_row(task index, row)`` for every finished task and ``on_lost(task index, reason)`` for a
#: task whose worker died while running it; each returns True to have the task run again.
OnRow = Callable[[int, dict[str, Any]], bool]
OnLost = Callable[[int, str], bool]


def mp_context() -> Any:
    """forkserver where available (safe with threads, cheap per worker), else spawn."""
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def _worker_main(conn: Connection, fn: RunFn) -> None:
    """Worker loop: receive a list of (index, case, method), send (index, row) for each; None stops."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        while True:
            chunk = conn.recv()
            if chunk is None:
                return
            for k, case, method in chunk:
                conn.send((k, fn(case, method)))
    except (EOFError, OSError, KeyboardInterrupt):  # the parent went away or stopped us
        return


class _Worker:
    def __init__(self, ctx: Any, fn: RunFn) -> None:
        parent, child = ctx.Pipe(duplex=True)
        self.conn: Connection = parent
        self.proc = ctx.Process(target=_worker_main, args=(child, fn), daemon=True)
        self.proc.start()
        child.close()
        #: task indices handed to this worker and not answered yet, in the order it runs them
        self.outstanding: deque[int] = deque()
        self.chunks: deque[int] = deque()  # sizes of the chunks in flight

    def send(self, chunk: list[tuple[int, dict[str, Any], str]]) -> None:
        self.conn.send(chunk)
        self.outstanding.extend(k for k, _, _ in chunk)
        self.chunks.append(len(chunk))

    def answered(self, k: int) -> None:
        self.outstanding.remove(k)
        self.chunks[0] -= 1
        if self.chunks[0] == 0:
            self.chunks.popleft()

    def stop(self, force: bool) -> None:
        if not force and self.proc.is_alive():
            try:
                self.conn.send(None)
            except (OSError, ValueError):
                pass
            self.proc.join(_JOIN_S)
        if self.proc.is_alive():
            self.proc.terminate()
            self.proc.join(_JOIN_S)
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join()
        self.conn.close()


def run_pool(
    tasks: Sequence[Task],
    indices: Sequence[int],
    fn: RunFn,
    workers: int,
    on_row: OnRow,
    on_lost: OnLost,
    chunk_size: int | None = None,
    ctx: Any = None,
) -> None:
    """Runs ``fn`` on ``tasks[k]`` for every k in ``indices`` on ``workers`` processes.

    Every run of a task ends in one callback: ``on_row`` with its row, or ``on_lost`` when the
    worker running it died; a callback returning True queues the task again (a retry). Tasks
    queued behind a lost one on the same worker are handed out again without a callback.

    Args:
        tasks: all tasks of the sweep, (case dict, method).
        indices: which of them to run.
        fn: a top-level function ``fn(case, method) -> row`` (see :func:`runner.run_case`).
        workers: number of worker processes (>= 1).
        on_row, on_lost: callbacks, called in the parent as results arrive.
        chunk_size: tasks per message; default ``max(1, min(16, n // (4 * workers)))`` (one
            message per case is mostly pickling and waking the parent, which shares the cores).
        ctx: a multiprocessing context (default :func:`mp_context`).

    Raises:
        KeyboardInterrupt (or whatever a signal handler raises): every worker is stopped first.
    """
    ctx = ctx or mp_context()
    pending: deque[int] = deque(indices)
    if not pending:
        return
    workers = max(1, min(int(workers), len(pending)))
    size = chunk_size or max(1, min(16, len(pending) // (4 * workers)))
    pool = [_Worker(ctx, fn) for _ in range(workers)]
    force = True
    try:
        while pending or any(w.outstanding for w in pool):
            for w in pool:  # two chunks in flight per worker: it never waits for the parent
                while pending and len(w.chunks) < 2:
                    chunk = [pending.popleft() for _ in range(min(size, len(pending)))]
                    w.send([(k, tasks[k][0], tasks[k][1]) for k in chunk])
            by_conn = {w.conn: w for w in pool}
            by_sentinel = {w.proc.sentinel: w for w in pool}
            for ready in wait([*by_conn, *by_sentinel], timeout=1.0):
                w = by_conn.get(ready) or by_sentinel.get(ready)  # type: ignore[arg-type]
                if w is None or w not in pool:
                    continue
                dead = _drain(w, on_row, pending)
                if dead or not w.proc.is_alive():
                    _bury(w, pool, pending, on_lost, ctx, fn)
        force = False
    finally:
        for w in pool:
            w.stop(force)


def _drain(w: _Worker, on_row: OnRow, pending: deque[int]) -> bool:
    """Reads every row the worker has sent; True when its channel broke (the worker is gone)."""
    while True:
        try:
            if not w.conn.poll():
                return False
            k, row = w.conn.recv()
        except Exception:  # noqa: BLE001 - EOF (it exited) or a message cut short when it was killed
            return True
        w.answered(k)
        if on_row(k, row):
            pending.append(k)


def _bury(w: _Worker, pool: list[_Worker], pending: deque[int], on_lost: OnLost, ctx: Any, fn: RunFn) -> None:
    """Replaces a dead worker: charges the task it was running, hands the rest out again."""
    w.proc.join(1.0)
    code = w.proc.exitcode
    lost = list(w.outstanding)
    w.outstanding.clear()
    w.stop(force=True)
    pool.remove(w)
    if lost:
        reason = f"worker process exited with code {code} while running this case" if code is not None else "worker process stopped answering"
        pending.extendleft(reversed(lost[1:]))
        if on_lost(lost[0], reason):
            pending.append(lost[0])
    if pending:
        pool.append(_Worker(ctx, fn))
