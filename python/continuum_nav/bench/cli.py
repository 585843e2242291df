"""The ``continuum-nav bench`` command: generate a family of cases, sweep methods, write a report.

:func:`bench_command` is a plain typer command function; the package CLI registers it
(``app.command("bench")(bench_command)``). Run standalone with ``python -m continuum_nav.bench.cli``.
"""

from __future__ import annotations

import json
import re
import signal
import sys
import threading
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Iterator, Optional

import typer
from rich.console import Console

from .._core import Scenario
from ..console import PROG
from . import registry
from .case_files import load_cases
from .journal import JOURNAL_NAME, Journal, JournalError
from .registry import generate
from .robots import load_robot_table
from .runner import METHODS, timed_run
from .sampling import GenerationError
from .summary import rich_table, summarize, write_outputs


#: The folder of OUT that holds the cases' scenario files with --robot or --cases.
CASES_DIR = "cases"


class Terminated(Exception):
    """SIGTERM arrived (raised in the main thread by :func:`interrupt_on_sigterm`)."""


@contextmanager
def interrupt_on_sigterm() -> Iterator[None]:
    """Turns SIGTERM into :class:`Terminated` in the main thread (then cleanup code runs), restored after."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        raise Terminated()

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _fail(message: str, code: int = 2) -> typer.Exit:
    """Prints one line on stderr and returns the exit (code 2: bad usage) to raise."""
    typer.echo(f"{PROG}: error: {message}", err=True)
    return typer.Exit(code)


def parse_families(family: str) -> list[str]:
    """``all``, one family or a comma-separated list -> family names (ValueError when unknown)."""
    names = [f.strip() for f in family.split(",") if f.strip()]
    every = registry.names()
    groups = {"all": every, "chapter": registry.names("chapter"), "hard": registry.names("hard"), "safety": registry.names("safety"),
              "independent": registry.names("independent")}
    expanded = [x for f in names for x in groups.get(f, (f,))]
    bad = [f for f in expanded if f not in every]
    if bad or not expanded:
        raise ValueError(
            f"unknown family {', '.join(map(repr, bad)) or repr(family)}; expected 'all', 'chapter', 'hard', 'safety', 'independent' or one of {', '.join(every)}"
        )
    return list(dict.fromkeys(expanded))


def parse_methods(methods: str) -> list[str]:
    """Comma-separated method names -> list (ValueError when unknown or empty)."""
    names = [m.strip() for m in methods.split(",") if m.strip()]
    bad = [m for m in names if m not in METHODS]
    if bad or not names:
        raise ValueError(f"unknown method {', '.join(map(repr, bad)) or repr(methods)}; expected a comma-separated list of {', '.join(METHODS)}")
    return list(dict.fromkeys(names))


def parse_overrides(items: list[str]) -> dict[str, object]:
    """``KEY=VALUE`` strings (VALUE a JSON number, boolean or string; a bare word is a string) -> dict."""
    out: dict[str, object] = {}
    for item in items:
        key, sep, value = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--navigator: expected KEY=VALUE, got {item!r}")
        try:
            out[key] = json.loads(value.strip())
        except json.JSONDecodeError:
            out[key] = value.strip()
    return out


def robot_tag(path: Path) -> str:
    """The suffix that marks cases generated for the robot of ``path``: ``@<file stem>`` (a case
    id ``<family>-<seed>-<index>`` alone would regenerate the default robot's case)."""
    return "@" + (re.sub(r"[^A-Za-z0-9_.-]+", "-", path.stem).strip("-") or "robot")


def family_cases(family: str, n: int, seed: int, robot: Optional[Path], note: Any = None) -> tuple[list[str], list[dict[str, Any]], Optional[dict[str, Any]]]:
    """(families, generated cases, robot table) of ``bench --family F [--robot FILE]``.

    With a robot, the families that keep their own robot are left out where a group (``all``,
    ``hard``) named them (``note(text)`` is told) and refused where named alone.

    Raises:
        ValueError: an unknown family, a bad robot file, or a family that refuses the robot.
        GenerationError: a family found no valid case.
    """
    families = parse_families(family)
    table = load_robot_table(robot) if robot is not None else None
    if table is not None:
        named = {f.strip() for f in family.split(",")}
        fixed = [f for f in families if registry.family(f).fixed_robot is not None]
        refused = [f for f in fixed if f in named]
        if refused:
            raise ValueError(f"--robot: family {refused[0]!r}: {registry.family(refused[0]).fixed_robot}")
        if fixed and note is not None:
            note(f"--robot: leaving out {', '.join(fixed)} (they keep their own robot)")
        families = [f for f in families if f not in fixed]
        if not families:
            raise ValueError("--robot: no family left to generate for the robot")
    cases: list[dict[str, Any]] = []
    for f in families:
        if note is not None:
            note(f"generating {n} {f} cases (seed {seed})" + (f" for the robot of {robot}" if robot is not None else ""))
        batch = generate(f, n, seed, robot=table)
        if robot is not None:
            tag = robot_tag(robot)
            batch = [{**c, "name": f"{c['name']}{tag}", "description": f"{c.get('description', '')}; robot of {robot.name}"} for c in batch]
        cases += batch
    return families, cases, table


def bench_command(
    family: Optional[str] = typer.Option(
        None, "--family", "-f", metavar="FAMILY", help=f"Scenario family: 'all', 'chapter' (the chapter's six), 'hard' (feasible by construction), 'safety' (a sphere driven into the still body), 'independent' (random robots, judged by the oracle) or one of {', '.join(registry.names())} (comma-separated for several). Required unless --cases."
    ),
    robot: Optional[Path] = typer.Option(
        None, "--robot", metavar="FILE",
        help="Generate the families' cases for the [robot] table of this scenario file (.toml or .json) instead of the default 3 x 0.1 m arm: goals and obstacles are placed relative to its size. Case names get the suffix @<file stem>.",
    ),
    cases_dir: Optional[Path] = typer.Option(
        None, "--cases", metavar="DIR",
        help="Run the scenario files (.toml, .json) in DIR instead of generating a family: files written by --export, or your own. Same tables, journal and figures.",
    ),
    n: int = typer.Option(100, "--n", "-n", min=1, metavar="N", help="Cases per family."),
    methods: str = typer.Option("guarded,electric,magnetic", "--methods", "-m", metavar="M1,M2", help="Comma-separated navigation methods (guarded: the default navigator; the chapter's electric, magnetic; none)."),
    workers: int = typer.Option(1, "--workers", "-w", min=1, metavar="W", help="Local worker processes (1: in this process)."),
    scheduler: Optional[str] = typer.Option(
        None, "--scheduler", metavar="ADDRESS", help="Dask distributed scheduler address, e.g. tcp://127.0.0.1:8786 (overrides --workers)."
    ),
    out: Path = typer.Option(Path("continuum-nav-out/bench"), "--out", "-o", metavar="DIR", help="Output folder for cases.parquet, summary.md/json and plots."),
    seed: int = typer.Option(0, "--seed", min=0, metavar="N", help="Base seed: case i of a family depends only on (family, seed, i)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="No progress bar and no table; print only where the files went."),
    navigator: Optional[list[str]] = typer.Option(
        None, "--navigator", metavar="KEY=VALUE", help="Override a navigator key of every case, KEY=VALUE (JSON value or a bare word), repeatable; e.g. priority=\"nullspace\" or gain=2.0."
    ),
    export: Optional[Path] = typer.Option(
        None, "--export", help="Write the generated cases as scenario files DIR/<case id>.toml and stop (no runs).",
        metavar="DIR",
    ),
    resume: bool = typer.Option(
        False, "--resume", help="Continue the sweep recorded in OUT/rows.jsonl (same family, n, seed, methods): keep its finished runs, run the rest."
    ),
    retries: int = typer.Option(1, "--retries", min=0, metavar="N", help="Runs of a failed case (an error or a dead worker) before its error stands."),
) -> None:
    """Benchmark navigation methods on seeded families of random scenarios.

    Every finished run is appended to OUT/rows.jsonl as it completes; an interrupted sweep
    (Ctrl-C, SIGTERM, a kill) keeps them and continues with --resume. Exit status: 0 when every
    run finished, 1 when runs failed after their retries, 130/143 when interrupted.
    """
    try:
        method_list = parse_methods(methods)
        overrides = parse_overrides(navigator or [])
    except ValueError as e:
        raise _fail(str(e)) from None
    if cases_dir is not None and (family is not None or robot is not None):
        raise _fail("--cases: runs the scenario files as they are; leave out --family and --robot")
    if cases_dir is None and family is None:
        raise _fail("--family: expected a family (or --cases DIR: a folder of scenario files)")

    console = Console()
    err_console = Console(stderr=True)
    robot_table = None
    try:
        if cases_dir is not None:
            cases = load_cases(cases_dir)
            families = [str(cases_dir)]
        else:
            assert family is not None
            note = None if quiet else (lambda text: err_console.print(text, markup=False))
            families, cases, robot_table = family_cases(family, n, seed, robot, note)
    except ValueError as e:
        raise _fail(str(e)) from None
    except GenerationError as e:
        raise _fail(str(e), code=1) from None
    if overrides:
        cases = [{**c, "navigator": {**c.get("navigator", {}), **overrides}} for c in cases]
        try:
            Scenario.from_dict(cases[0])
        except ValueError as e:
            raise _fail(f"--navigator: {e}") from None
    if export is not None:
        from .export import export_cases

        try:
            written = export_cases(cases, export)
        except (OSError, ValueError) as e:
            raise _fail(f"--export {export}: {e}", code=1) from None
        console.print(f"wrote {len(written)} scenario files to {export}/ (replay one: {PROG} run {written[0]})", soft_wrap=True, markup=False)
        return

    if cases_dir is not None:
        meta: dict[str, Any] = {"cases": str(cases_dir), "n": len(cases), "methods": ",".join(method_list)}
    else:
        meta = {"families": ",".join(families), "n": n, "seed": seed, "methods": ",".join(method_list)}
    if robot is not None:
        meta["robot"] = f"{robot} ({json.dumps(robot_table, sort_keys=True)})"
    if overrides:
        meta["navigator"] = ", ".join(f"{k}={v}" for k, v in overrides.items())
    runs = len(cases) * len(method_list)
    try:
        journal = Journal(Path(out) / JOURNAL_NAME, {**meta, "navigator": overrides}, runs, resume=resume)
    except (JournalError, OSError) as e:
        raise _fail(str(e)) from None
    if resume and not quiet:
        err_console.print(f"resuming {journal.path}: {len(journal.kept)} of {runs} runs kept", markup=False)
    if cases_dir is not None or robot is not None:
        # their names do not regenerate them (a robot of the user's, files of the user's): keep
        # the scenarios beside the rows, so that the folder replays on its own (view --bench)
        from .export import export_cases

        try:
            export_cases(cases, Path(out) / CASES_DIR)
        except (OSError, ValueError) as e:
            raise _fail(f"--out {out}: {e}", code=1) from None
    try:
        with journal, interrupt_on_sigterm():
            rows, throughput = timed_run(cases, method_list, workers=workers, scheduler=scheduler, progress=not quiet,
                                         journal=journal, retries=retries)
    except (KeyboardInterrupt, Terminated) as e:
        code = 143 if isinstance(e, Terminated) else 130
        typer.echo(f"{PROG}: interrupted: the finished runs are kept in {journal.path}; continue with the same command and --resume", err=True)
        raise typer.Exit(code) from None
    paths = write_outputs(rows, out, throughput=throughput, meta=meta)
    paths["journal"] = journal.path
    if not quiet:
        console.print(rich_table(summarize(rows), width=console.width))
        console.print(
            f"{throughput['cases']} cases, {throughput['runs']} runs in {throughput['wall_s']:.1f} s "
            f"({throughput['cases_per_s']:.2f} cases/s, {throughput['executor']})"
        )
    n_err = sum(r["error"] is not None for r in rows)
    n_retried = sum((r.get("attempts") or 1) > 1 for r in rows)
    console.print(f"wrote {Path(out)}/: {', '.join(p.name for p in paths.values())}", soft_wrap=True)
    if n_retried:
        err_console.print(f"{n_retried} of {len(rows)} runs were retried ({n_retried - n_err} then finished)", markup=False)
    if n_err:
        typer.echo(f"{PROG}: {n_err} of {len(rows)} runs failed (after {retries} retr{'y' if retries == 1 else 'ies'}); see {Path(out) / 'summary.md'}", err=True)
        raise typer.Exit(1)


def main(argv: Optional[list[str]] = None) -> None:
    """Standalone entry point: ``python -m continuum_nav.bench.cli --family all -n 10``."""
    app = typer.Typer(add_completion=False)
    app.command("bench")(bench_command)

    @app.callback()
    def _root() -> None:  # keep "bench" as an explicit subcommand
        pass

    app(args=argv if argv is not None else ["bench", *sys.argv[1:]], prog_name="continuum-nav")


if __name__ == "__main__":
    main()
