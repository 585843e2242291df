"""What the command line shows: one-line errors with an exit status, and progress bars (rich, on
stderr). Used by every command (``run``, ``bench``, ...) and by the benchmark runner."""

from __future__ import annotations

import re
from contextlib import contextmanager
from typing import Any, Callable, Iterator

import typer
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

#: Program name in messages.
PROG = "continuum-nav"

__all__ = ["PROG", "Fail", "core_message", "errors", "one_line", "progress_bar"]


class Fail(Exception):
    """An expected failure: one line for stderr and an exit status (2: bad input or usage)."""

    def __init__(self, message: str, code: int = 2):
        super().__init__(message)
        self.code = code


_SNIPPET = re.compile(r"^\s*\d*\s*\|")  # source excerpts of parser errors ("3 | radius = 0")


def one_line(message: str) -> str:
    """Collapse a (possibly multi-line) error message to one line."""
    lines = [ln.strip() for ln in str(message).splitlines() if ln.strip() and not _SNIPPET.match(ln)]
    return " ".join(lines) or " ".join(str(message).split())


def core_message(exc: BaseException) -> str:
    """The core's error text on one line, without its ``scenario: `` prefix."""
    msg = one_line(str(exc))
    return msg[len("scenario: ") :] if msg.startswith("scenario: ") else msg


@contextmanager
def errors() -> Iterator[None]:
    """Turns :class:`Fail` into one stderr line and its exit status, Ctrl-C into status 130."""
    try:
        yield
    except Fail as e:
        typer.echo(f"{PROG}: error: {e}", err=True)
        raise typer.Exit(e.code)
    except KeyboardInterrupt:
        typer.echo(f"{PROG}: interrupted", err=True)
        raise typer.Exit(130)


#: ``advance(n=1, failed=False)``: n more items done, of which some failed.
Advance = Callable[..., None]


@contextmanager
def progress_bar(total: int, label: str, enabled: bool = True) -> Iterator[Advance]:
    """A progress bar on stderr with a count of failures; yields ``advance(n=1, failed=False)``."""
    if not enabled:
        yield lambda n=1, failed=False: None
        return
    progress = Progress(
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[errors]} errors"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
        console=Console(stderr=True),
        transient=False,
    )
    with progress:
        task = progress.add_task(label, total=total, errors=0)
        failures = 0

        def advance(n: int = 1, failed: bool = False) -> None:
            nonlocal failures
            failures += int(failed)
            progress.update(task, advance=n, errors=failures)

        yield advance


def stderr_console(quiet: bool = False) -> Any:
    """A rich console on stderr (no highlighting)."""
    return Console(stderr=True, highlight=False, quiet=quiet)
