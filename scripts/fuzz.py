"""Fuzzes every public entry point of continuum_nav with random, often hostile, arguments.

Each call must end in a ValueError/TypeError with a non-empty one-line message (for a scenario
file: one that starts with the key path at fault), or return a finite result. Outcomes are counted per entry point and in total:

    ok-finite, ValueError, TypeError            fine
    other-exception, non-finite-output          a bug (another exception type, a multi-line or
                                                empty message, a NaN/inf out)
    crash, hang                                 a bug (the worker process died, or one call ran
                                                longer than --hang-s)

Calls run in worker subprocesses, so an abort or a segfault is counted instead of ending the run.
Call i draws its arguments from ``random.Random(seed * 2**32 + i)``: ``--replay I`` reruns it.

    python scripts/fuzz.py --calls 1000000 --seed 0 --workers 2 --write-readme

exits non-zero when anything but the first three outcomes occurred. The generators are also used
by tests/test_fuzz.py (hypothesis feeds them its ``randoms()``).
"""

from __future__ import annotations

import argparse
import math
import multiprocessing as mp
import os
import platform
import random
import sys
import time
from pathlib import Path
from typing import Any, Callable

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import fuzz_cases as cases  # noqa: E402,F401 - beside this script
import fuzz_mutations as mutations  # noqa: E402,F401
from fuzz_cases import ENTRY_POINTS, FINE, NAMES, OUTCOMES, ROOT  # noqa: E402,F401


def finite(x: Any) -> bool:
    """Whether every number in a call's result is finite (SimResult: its per-tick arrays; a
    missing tip reading is a NaN row by design, and clearance is +inf without obstacles)."""
    import continuum_nav as cn

    if x is None or isinstance(x, (bool, str, np.bool_)):
        return True
    if isinstance(x, (int, np.integer)):
        return True
    if isinstance(x, (float, np.floating)):
        return math.isfinite(x)
    if isinstance(x, np.ndarray):
        return x.dtype.kind not in "fc" or bool(np.isfinite(x).all())
    if isinstance(x, dict):
        return all(finite(v) for v in x.values())
    if isinstance(x, (list, tuple)):
        return all(finite(v) for v in x)
    if isinstance(x, (cn.Robot, cn.Scenario, cn.Spheres, cn.PointCloud, cn.Navigator, cn.MultistageEKF)):
        return True
    if hasattr(x, "metrics") and hasattr(x, "clearance"):
        c = np.asarray(x.clearance)
        ok = not np.isnan(c).any()
        if x.recorded:
            ok &= all(finite(np.asarray(getattr(x, f))) for f in ["q_true", "q_est", "commands", "tips_true", "tips_est", "goals", "spheres", "tip_error", "t"])
            m = np.asarray(x.measurements)
            ok &= bool(np.isfinite(m).all(axis=-1).__or__(np.isnan(m).all(axis=-1)).all())
        return bool(ok)
    return True


def outcome(fn: Callable[[random.Random], Any], rng: random.Random) -> tuple[str, str]:
    """(outcome, detail) of one call."""
    try:
        res = fn(rng)
    except (ValueError, TypeError) as e:
        msg = str(e)
        if not msg.strip() or "\n" in msg.strip():
            return "other-exception", f"{type(e).__name__} with a {'multi-line' if msg.strip() else 'empty'} message: {msg[:200]!r}"
        return type(e).__name__, msg[:200]
    except Exception as e:  # noqa: BLE001 - counting every other exception is the point
        return "other-exception", f"{type(e).__name__}: {str(e)[:200]}"
    if not finite(res):
        return "non-finite-output", repr(res)[:200]
    return "ok-finite", ""


def call_rng(seed: int, i: int) -> random.Random:
    return random.Random(seed * 2**32 + i)


def do_call(seed: int, i: int) -> tuple[str, str, str]:
    rng = call_rng(seed, i)
    name = NAMES[rng.randrange(len(NAMES))]
    oc, detail = outcome(ENTRY_POINTS[name], rng)
    return name, oc, detail



# ---------------------------------------------------------------------------------------------
# Workers

def _worker(seed: int, start: int, stop: int, step: int, counts: Any, current: Any, samples: Any) -> None:
    np.seterr(all="ignore")
    import warnings

    warnings.simplefilter("ignore")
    k = len(OUTCOMES)
    for i in range(start, stop, step):
        current.value = i
        name, oc, detail = do_call(seed, i)
        counts[NAMES.index(name) * k + OUTCOMES.index(oc)] += 1
        if oc not in FINE:
            samples.put((i, name, oc, detail))
    current.value = stop + step  # done


def run(calls: int, seed: int, workers: int, hang_s: float, progress: bool = True) -> tuple[np.ndarray, list]:
    """Runs calls 0..calls-1 over `workers` subprocesses; returns (counts [entry, outcome], samples)."""
    ctx = mp.get_context("spawn")
    k = len(OUTCOMES)
    total = np.zeros((len(NAMES), k), dtype=np.int64)
    samples_q = ctx.Queue()
    samples: list = []
    # Worker w takes calls w, w + workers, ...; after a crash or a hang it restarts past that call.
    jobs: dict[int, dict[str, Any]] = {}

    def start(w: int, first: int) -> None:
        counts = ctx.Array("q", len(NAMES) * k, lock=False)
        current = ctx.Value("q", first, lock=False)
        p = ctx.Process(target=_worker, args=(seed, first, calls, workers, counts, current, samples_q), daemon=True)
        p.start()
        jobs[w] = {"p": p, "counts": counts, "current": current, "last": first, "since": time.monotonic()}

    def harvest(j: dict[str, Any]) -> None:
        total[:] += np.frombuffer(j["counts"], dtype=np.int64).reshape(len(NAMES), k)

    for w in range(min(workers, calls)):
        start(w, w)
    t0 = time.monotonic()
    last_print = t0
    while jobs:
        time.sleep(0.2)
        while not samples_q.empty():
            samples.append(samples_q.get())
        for w, j in list(jobs.items()):
            cur = j["current"].value
            p = j["p"]
            if cur != j["last"]:
                j["last"], j["since"] = cur, time.monotonic()
            if not p.is_alive():
                p.join()
                harvest(j)
                del jobs[w]
                if cur < calls:  # died in call `cur`
                    name, _, _ = _name_of(seed, cur)
                    total[NAMES.index(name), OUTCOMES.index("crash")] += 1
                    samples.append((cur, name, "crash", f"exit code {p.exitcode}"))
                    if cur + workers < calls:
                        start(w, cur + workers)
            elif time.monotonic() - j["since"] > hang_s:
                p.kill()
                p.join()
                harvest(j)
                del jobs[w]
                name, _, _ = _name_of(seed, cur)
                total[NAMES.index(name), OUTCOMES.index("hang")] += 1
                samples.append((cur, name, "hang", f"over {hang_s} s"))
                if cur + workers < calls:
                    start(w, cur + workers)
        if progress and time.monotonic() - last_print > 30:
            last_print = time.monotonic()
            done = sum(int(np.frombuffer(j["counts"], dtype=np.int64).sum()) for j in jobs.values()) + int(total.sum())
            print(f"  {done}/{calls} calls, {time.monotonic() - t0:.0f} s", file=sys.stderr, flush=True)
    while not samples_q.empty():
        samples.append(samples_q.get())
    return total, sorted(samples)


def _name_of(seed: int, i: int) -> tuple[str, str, str]:
    rng = call_rng(seed, i)
    return NAMES[rng.randrange(len(NAMES))], "", ""


# ---------------------------------------------------------------------------------------------
# Reporting

def table(total: np.ndarray) -> str:
    head = "| entry point | " + " | ".join(OUTCOMES) + " | calls |"
    rows = [head, "|" + "---|" * (len(OUTCOMES) + 2)]
    for n, row in zip(NAMES, total):
        rows.append(f"| {n} | " + " | ".join(str(int(v)) for v in row) + f" | {int(row.sum())} |")
    t = total.sum(axis=0)
    rows.append("| **total** | " + " | ".join(f"**{int(v)}**" for v in t) + f" | **{int(t.sum())}** |")
    return "\n".join(rows)


BEGIN, END = "<!-- fuzz-table -->", "<!-- /fuzz-table -->"


def readme_block(total: np.ndarray, command: str, seconds: float) -> str:
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    machine = f"{cpu}, {os.cpu_count()} CPUs, Python {platform.python_version()}"
    return (f"Generated by `{command}` ({seconds:.0f} s; machine: {machine}). "
            f"Counts by outcome per entry point; every outcome but the first three would be a bug.\n\n{table(total)}\n")


def write_readme(block: str, path: Path | None = None) -> None:
    """Writes the block's body between the markers of docs/bad-input.md (or ``path``;
    :func:`continuum_nav.bench.blocks.write_block`)."""
    from continuum_nav.bench.blocks import page_paths, write_block

    for p in [path] if path is not None else page_paths("fuzz-table", ROOT):
        write_block(p, block, BEGIN, END, append=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--calls", type=int, default=1_000_000)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--hang-s", type=float, default=60.0, help="a call running longer than this counts as a hang")
    ap.add_argument("--replay", type=int, default=None, help="rerun call I in this process and print its outcome")
    ap.add_argument("--write-docs", "--write-readme", dest="write_readme", action="store_true",
                    help="write the totals into docs/bad-input.md's fuzz-table block")
    a = ap.parse_args(argv)
    if a.replay is not None:
        name, oc, detail = do_call(a.seed, a.replay)
        print(name, oc, detail)
        return 0 if oc in FINE else 1
    t0 = time.monotonic()
    total, samples = run(a.calls, a.seed, max(1, a.workers), a.hang_s)
    seconds = time.monotonic() - t0
    print(table(total))
    bad = [s for s in samples if s[2] not in FINE]
    for i, name, oc, detail in bad[:50]:
        print(f"call {i} ({name}): {oc}: {detail}  [replay: --seed {a.seed} --replay {i}]")
    if a.write_readme:
        cmd = f"python scripts/fuzz.py --calls {a.calls} --seed {a.seed} --workers {a.workers} --write-readme"
        write_readme(readme_block(total, cmd, seconds))
    bad_count = int(total[:, [OUTCOMES.index(o) for o in OUTCOMES if o not in FINE]].sum())
    print(f"{int(total.sum())} calls in {seconds:.0f} s; {bad_count} outside ok-finite/ValueError/TypeError")
    return 1 if bad_count else 0


if __name__ == "__main__":
    sys.exit(main())
