"""The sweep journal: every finished run appended to ``rows.jsonl`` the moment it completes.

Line 1 is a header naming the sweep (families, n, seed, methods, overrides, the number of runs);
every further line is one row of :func:`continuum_nav.bench.runner.run_case` (JSON, with
``Infinity`` for an infinite clearance). A killed or interrupted sweep keeps every line written
before it stopped (each is flushed as it is written, and synced to disk at least once a second),
and ``--resume`` continues it: the runs with a row without error are kept, the rest are run. A
last line cut short by a kill is ignored (and counted).
"""

from __future__ import annotations

import json
import os
import stat
import time
from pathlib import Path
from typing import Any, Iterable

#: File name of the journal in a sweep's output folder.
JOURNAL_NAME = "rows.jsonl"
#: Format version in the header; a journal of another version is not resumed.
VERSION = 1
#: Longest time between two fsyncs of the journal [s].
_SYNC_S = 1.0


class JournalError(ValueError):
    """A journal that cannot be resumed (or would be overwritten unfinished); the message says why."""


def _regular_or_absent(path: Path) -> None:
    """Refuses a journal path that exists but is no regular file (a FIFO would block, a device
    such as /dev/zero never ends)."""
    try:
        mode = path.stat().st_mode
    except FileNotFoundError:
        return
    except OSError as e:
        raise JournalError(f"{path}: cannot use it as the sweep journal ({e.strerror or e})") from None
    if not stat.S_ISREG(mode):
        raise JournalError(f"{path}: expected the sweep journal to be a regular file, got {'a folder' if stat.S_ISDIR(mode) else 'a FIFO, device or socket'}; "
                           "use another --out or remove it")


def _key(row: dict[str, Any]) -> tuple[str, str]:
    return (str(row.get("case")), str(row.get("method")))


def read_journal(path: str | Path) -> tuple[dict[str, Any], list[dict[str, Any]], int]:
    """Reads a journal.

    Returns:
        (header, rows, bad) where rows are in file order and bad counts lines that could not be
        parsed (a line cut short by a kill).

    Raises:
        JournalError: the file has no valid header.
    """
    path = Path(path)
    _regular_or_absent(path)
    with path.open("rb") as fh:
        data = fh.read()
    try:
        lines = data.decode("utf-8").split("\n")
    except UnicodeDecodeError as e:
        raise JournalError(f"{path}: not a continuum-nav sweep journal (not UTF-8 text: byte 0x{data[e.start]:02x} at offset {e.start}); "
                           "use another --out or delete the file") from None
    try:
        head = json.loads(lines[0])
    except (json.JSONDecodeError, IndexError, RecursionError):
        head = None
    if not isinstance(head, dict) or "sweep" not in head:
        raise JournalError(f"{path}: not a continuum-nav sweep journal (line 1 is not its header)")
    rows, bad = [], 0
    for line in lines[1:]:
        if not line.strip():
            continue
        try:
            row = json.loads(line)
        except (json.JSONDecodeError, RecursionError):
            bad += 1
            continue
        if isinstance(row, dict) and "case" in row and "method" in row:
            rows.append(row)
        else:
            bad += 1
    return head, rows, bad


class Journal:
    """Appends rows of one sweep to ``path``.

    Args:
        path: the journal file (its folder is created).
        sweep: what identifies the sweep (JSON-serialisable; compared on resume).
        runs: the number of runs of the whole sweep.
        resume: continue an existing journal of the same sweep instead of starting afresh.

    Raises:
        JournalError: resuming a journal of another sweep, or starting afresh over an unfinished
            one (its results would be lost: resume it or write elsewhere).
    """

    def __init__(self, path: str | Path, sweep: dict[str, Any], runs: int, *, resume: bool = False) -> None:
        self.path = Path(path)
        self.header = {"sweep": json.loads(json.dumps(sweep)), "runs": int(runs), "version": VERSION}
        #: rows kept from the journal being resumed, by (case, method); error rows are not kept
        self.kept: dict[tuple[str, str], dict[str, Any]] = {}
        #: lines of the resumed journal that could not be read
        self.bad_lines = 0
        _regular_or_absent(self.path)
        exists = self.path.is_file() and self.path.stat().st_size > 0
        if resume and exists:
            head, rows, self.bad_lines = read_journal(self.path)
            if head.get("version") != VERSION or head.get("sweep") != self.header["sweep"] or head.get("runs") != self.header["runs"]:
                raise JournalError(
                    f"--resume: {self.path} was written by another sweep ({_describe(head.get('sweep'))}), "
                    f"not this one ({_describe(self.header['sweep'])}); use another --out or drop --resume"
                )
            for row in rows:  # the last line of a run wins (a retried run writes twice)
                self.kept[_key(row)] = row
            self.kept = {k: r for k, r in self.kept.items() if not r.get("error")}
            mode = "a"
        else:
            if exists and not resume:
                try:
                    head, rows, _ = read_journal(self.path)
                except JournalError:
                    head, rows = None, []
                finished = len({_key(r) for r in rows})
                if head is not None and finished < int(head.get("runs", 0)):
                    raise JournalError(
                        f"{self.path} holds an unfinished sweep ({finished} of {head.get('runs')} runs): continue it "
                        f"with --resume, or choose another --out (or delete the file) to start afresh"
                    )
            self.path.parent.mkdir(parents=True, exist_ok=True)
            mode = "w"
        self._fh = self.path.open(mode, encoding="utf-8")
        if mode == "w":
            self._write(self.header)
        elif self.bad_lines:
            self._fh.write("\n")  # a line cut short must not swallow the next row
        self._synced = time.monotonic()
        self.sync()

    def _write(self, obj: dict[str, Any]) -> None:
        self._fh.write(json.dumps(obj, allow_nan=True) + "\n")
        self._fh.flush()

    def append(self, row: dict[str, Any]) -> None:
        """Writes one row (flushed to the OS at once, synced to disk at most a second later)."""
        self._write(row)
        if time.monotonic() - self._synced >= _SYNC_S:
            self.sync()

    def sync(self) -> None:
        self._fh.flush()
        os.fsync(self._fh.fileno())
        self._synced = time.monotonic()

    def close(self) -> None:
        if not self._fh.closed:
            self.sync()
            self._fh.close()

    def __enter__(self) -> "Journal":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _describe(sweep: Any) -> str:
    if not isinstance(sweep, dict):
        return repr(sweep)
    return ", ".join(f"{k}={v}" for k, v in sweep.items())


def unique_rows(rows: Iterable[dict[str, Any]]) -> list[dict[str, Any]]:
    """The last row of each (case, method), in first-seen order."""
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for r in rows:
        out[_key(r)] = r
    return list(out.values())
