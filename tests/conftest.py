"""Fixtures shared by the test files."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="module")
def bench_app():
    """A Typer app with the ``bench`` command alone (the CLI's, without the other commands)."""
    typer = pytest.importorskip("typer")
    from continuum_nav.bench.cli import bench_command

    app = typer.Typer()
    app.command("bench")(bench_command)

    @app.callback()
    def _root():
        pass

    return app
