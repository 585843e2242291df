"""The ``continuum-nav view`` command (registered by :mod:`continuum_nav.cli`).

``continuum-nav view SCENARIO|FILE|RUN_DIR [--port P] [--host H] [--method M] [--seed N] [--paused]``
    live closed loop of a built-in scenario or a .toml file, or the replay of a folder that
    ``continuum-nav run`` wrote.
``continuum-nav view --bench DIR [--case NAME]``
    pick a case of a benchmark folder (``continuum-nav bench --out DIR``) and replay it.

Serves on 127.0.0.1 unless ``--host`` says otherwise, prints the URL, runs until Ctrl-C (exit 0).
Bad input (scenario, folder, option) is one ``continuum-nav: error: ...`` line and exit 2.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Any, Optional

import typer

from .. import _core

__all__ = ["view_command", "run_view"]


def run_view(source: Optional[str], bench: Optional[Path], host: str, port: int, method: Optional[str],
             seed: Optional[int], paused: bool, case: Optional[str]) -> Any:
    """Builds the viewer for the given arguments and serves it until Ctrl-C (the command's body).

    Raises:
        continuum_nav.console.Fail: bad arguments (status 2) or viser missing (status 1).
    """
    from ..loading import check_method as _check_method, load_scenario
    from ..console import Fail as _Fail, core_message as _core_message

    if (source is None) == (bench is None):
        raise _Fail("view: expected exactly one of SCENARIO|FILE|RUN_DIR and --bench DIR")
    if not 0 <= port <= 65535:
        raise _Fail(f"--port: expected 0..65535, got {port}")
    m = _check_method(method)
    try:
        from . import app
    except ImportError as e:
        raise _Fail(f"the 3D view needs viser ({e}); install it with: pip install 'continuum-nav[view]'", code=1)
    from .replay import ReplayError, is_run_dir

    try:
        if bench is not None:
            if not bench.is_dir():
                raise _Fail(f"--bench: {bench}: no such benchmark folder")
            viewer = app.open_bench(bench, host=host, port=port, playing=not paused, case=case)
        elif Path(source).is_dir():  # type: ignore[arg-type]
            if not is_run_dir(source):  # type: ignore[arg-type]
                raise _Fail(f"{source}: not a run folder (no trajectory.parquet); give a scenario name, a .toml file or a folder written by `continuum-nav run`")
            viewer = app.open_replay(source, host=host, port=port, playing=not paused)  # type: ignore[arg-type]
        else:
            scenario, label = load_scenario(source)  # type: ignore[arg-type]
            try:
                scenario.robot()
            except ValueError as e:
                raise _Fail(f"{label}: {_core_message(e)}")
            viewer = app.open_live(scenario, host=host, port=port, method=m, seed=seed, playing=not paused)
    except ReplayError as e:
        raise _Fail(str(e))
    except OSError as e:  # e.g. the address cannot be bound
        raise _Fail(f"--host/--port: cannot serve on {host}:{port} ({e.strerror or e})", code=1)
    typer.echo(f"continuum-nav view: serving {viewer.url}  (Ctrl-C to stop)")
    sys.stdout.flush()
    try:
        viewer.run()
    except KeyboardInterrupt:
        pass
    finally:
        viewer.stop()
    typer.echo("continuum-nav view: stopped")
    return viewer


def view_command(
    source: Optional[str] = typer.Argument(None, metavar="SCENARIO|FILE|RUN_DIR",
                                           help="A built-in scenario name, a .toml file (live), or a `run` output folder (replay)."),
    bench: Optional[Path] = typer.Option(None, "--bench", metavar="DIR", help="Replay a case of this benchmark output folder."),
    case: Optional[str] = typer.Option(None, "--case", help="With --bench: the case to show first (name, or 'name / method')."),
    port: int = typer.Option(8080, "--port", "-p", help="Port (0: any free one; a busy port moves on to the next)."),
    host: str = typer.Option("127.0.0.1", "--host", help="Address to bind; 0.0.0.0 exposes the view to the network."),
    method: Optional[str] = typer.Option(None, "--method", "-m", metavar="|".join(_core.METHODS),
                                         help="Live: navigation method (default: the scenario's)."),
    seed: Optional[int] = typer.Option(None, "--seed", "-s", min=0, help="Live: sensor noise seed (default: the scenario's)."),
    paused: bool = typer.Option(False, "--paused", help="Start paused."),
) -> None:
    """Interactive 3D view in the browser: live closed loop, replay of a run, or a benchmark case."""
    from ..console import errors as _errors

    with _errors():
        run_view(source, bench, host, port, method, seed, paused, case)
