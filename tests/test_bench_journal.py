"""Sweeps that lose nothing: the journal, retries, dead workers, interrupts and --resume."""

from __future__ import annotations

import json
import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from typer.testing import CliRunner

from continuum_nav import bench
from continuum_nav.bench import runner as bench_runner
from continuum_nav.bench.journal import Journal, JournalError, read_journal
from continuum_nav.bench.pool import run_pool
from continuum_nav.bench.runner import without_timing
from continuum_nav.cli import app

SHORT = 1.0  # simulated seconds per case


def _cases(n: int, family: str = "static-clutter") -> list[dict]:
    return [{**c, "duration": SHORT} for c in bench.generate(family, n, seed=5)]


# ------------------------------------------------------------------------------------ journal


def test_journal_keeps_rows_and_ignores_a_line_cut_short(tmp_path):
    path = tmp_path / "rows.jsonl"
    rows = bench.run_cases(_cases(3), ["magnetic"], progress=False)
    with Journal(path, {"families": "x"}, 3) as j:
        for r in rows[:2]:
            j.append(r)
    with path.open("a") as fh:  # a kill in the middle of a write
        fh.write(json.dumps(rows[2])[:40])
    head, got, bad = read_journal(path)
    assert head["runs"] == 3 and bad == 1
    assert got == rows[:2]  # exact round trip, inf clearances included
    j = Journal(path, {"families": "x"}, 3, resume=True)
    assert set(j.kept) == {(r["case"], r["method"]) for r in rows[:2]} and j.bad_lines == 1
    j.append(rows[2])
    j.close()
    assert read_journal(path)[1] == rows  # the cut line did not swallow the next row


def test_journal_refuses_another_sweep_and_overwriting_an_unfinished_one(tmp_path):
    path = tmp_path / "rows.jsonl"
    with Journal(path, {"families": "a", "n": 2}, 2) as j:
        j.append({"case": "c0", "method": "guarded", "error": None})
    with pytest.raises(JournalError, match="another sweep"):
        Journal(path, {"families": "a", "n": 3}, 3, resume=True)
    with pytest.raises(JournalError, match=r"unfinished sweep \(1 of 2 runs\).*--resume"):
        Journal(path, {"families": "a", "n": 2}, 2)
    with Journal(path, {"families": "a", "n": 2}, 2, resume=True) as j:
        j.append({"case": "c1", "method": "guarded", "error": None})
    Journal(path, {"families": "b"}, 1).close()  # a finished sweep may be replaced
    assert read_journal(path)[0]["sweep"] == {"families": "b"} and read_journal(path)[1] == []


def test_error_rows_are_not_kept_on_resume(tmp_path):
    path = tmp_path / "rows.jsonl"
    with Journal(path, {"f": 1}, 2) as j:
        j.append({"case": "c0", "method": "m", "error": "ValueError: x"})
        j.append({"case": "c1", "method": "m", "error": None})
    assert set(Journal(path, {"f": 1}, 2, resume=True).kept) == {("c1", "m")}


# -------------------------------------------------------------------------------------- retries


def test_a_failing_case_is_retried_once_and_counted():
    bad = {"name": "bad-0-0000", "robot": {"segments": 0}}
    rows = bench.run_cases([bad, *_cases(1)], ["magnetic"], progress=False)
    by = {r["case"]: r for r in rows}
    assert by["bad-0-0000"]["attempts"] == 2 and by["bad-0-0000"]["error"].startswith("ValueError")
    good = next(r for r in rows if r["case"] != "bad-0-0000")
    assert good["attempts"] == 1 and good["error"] is None
    (again,) = bench.run_cases([bad], ["magnetic"], progress=False, retries=0)
    assert again["attempts"] == 1


def _dies(case: dict, method: str) -> dict:
    """A run that kills its own worker: always for 'always-*' cases, the first time for 'once-*'."""
    name = case["name"]
    marker = Path(case["marker_dir"]) / name
    if name.startswith("always") or (name.startswith("once") and not marker.exists()):
        marker.touch()
        os.kill(os.getpid(), signal.SIGKILL)
    return {"case": name, "method": method, "error": None}


@pytest.mark.skipif("fork" not in multiprocessing.get_all_start_methods(), reason="needs fork to send a test function to workers")
def test_a_dead_worker_charges_only_the_case_it_was_running(tmp_path):
    names = [f"ok-{i}" for i in range(20)] + ["once-0", "always-0"]
    tasks = [({"name": n, "marker_dir": str(tmp_path)}, "m") for n in names]
    rows: dict[int, list] = {}
    lost: dict[int, list] = {}

    def on_row(k, row):
        rows.setdefault(k, []).append(row)
        return False

    def on_lost(k, reason):
        lost.setdefault(k, []).append(reason)
        return len(lost[k]) < 2  # one retry

    run_pool(tasks, range(len(tasks)), _dies, 2, on_row, on_lost, chunk_size=4, ctx=multiprocessing.get_context("fork"))
    once, always = names.index("once-0"), names.index("always-0")
    assert set(lost) == {once, always}
    assert len(lost[once]) == 1 and len(lost[always]) == 2 and "exited with code -9" in lost[always][0]
    assert set(rows) == set(range(len(tasks))) - {always}  # every other case ran, exactly once
    assert all(len(v) == 1 for v in rows.values())


def test_cli_exits_1_when_runs_fail_after_their_retry(tmp_path, monkeypatch):
    calls = []

    def failing(case, method):
        calls.append(case["name"])
        return {**bench_runner._row(case, method), "error": "RuntimeError: boom"}

    monkeypatch.setattr(bench_runner, "run_case", failing)  # workers=1 runs in this process
    res = CliRunner().invoke(app, ["bench", "-f", "static-clutter", "-n", "2", "-m", "magnetic", "-o", str(tmp_path), "-q"])
    assert res.exit_code == 1, res.output
    assert "2 of 2 runs failed (after 1 retry)" in res.output
    assert len(calls) == 4  # two cases, each run twice
    assert len(read_journal(tmp_path / "rows.jsonl")[1]) == 4  # every attempt is on disk


# ------------------------------------------------------------------------------- interrupt, resume


def _children(pid: int) -> set[int]:
    out = set()
    for p in Path("/proc").iterdir():
        if p.name.isdigit():
            try:
                ppid = int((p / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            if ppid == pid:
                out.add(int(p.name))
    return out


def _alive(pid: int) -> bool:
    try:
        state = (Path("/proc") / str(pid) / "stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process table from /proc")
@pytest.mark.parametrize("sig, code", [(signal.SIGTERM, 143), (signal.SIGINT, 130)])
def test_an_interrupted_sweep_keeps_its_rows_stops_its_workers_and_resumes(tmp_path, sig, code):
    out = tmp_path / "out"
    args = [sys.executable, "-m", "continuum_nav.cli", "bench", "-f", "static-clutter", "-n", "300", "-m", "guarded", "-w", "2", "-o", str(out), "-q"]
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(args, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    journal = out / "rows.jsonl"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and (not journal.exists() or len(journal.read_text().splitlines()) < 12):
        time.sleep(0.05)
    helpers = set()
    for c in _children(proc.pid):  # the forkserver and the resource tracker, and the workers under them
        helpers |= {c} | _children(c)
    assert helpers, "the sweep should run worker processes"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == code, err
    assert "--resume" in err and "Traceback" not in err
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and any(_alive(p) for p in helpers):
        time.sleep(0.1)
    assert not [p for p in helpers if _alive(p)], "workers or helpers outlived the sweep"
    head, kept, _ = read_journal(journal)
    assert 11 <= len(kept) < 300 and head["runs"] == 300
    # the rows on disk are those of an uninterrupted run, and --resume runs only the rest
    res = subprocess.run([*args, "--resume"], env=env, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    got = read_journal(journal)[1]
    assert len(got) == 300 and got[: len(kept)] == kept
    cases = bench.generate("static-clutter", 300, seed=0)
    sample = [cases[i] for i in (0, 150, 299)]
    want = {r["case"]: r for r in without_timing(bench.run_cases(sample, ["guarded"], progress=False))}
    have = {r["case"]: r for r in without_timing(got)}
    assert all(have[k] == v for k, v in want.items())
