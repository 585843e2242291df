"""Fixtures shared by the test files."""

from __future__ import annotations

import signal
import threading

import pytest


@pytest.fixture(autouse=True)
def _sigint_as_a_terminal_gives_it():
    """Every test starts with Python's own SIGINT handler and SIGINT/SIGTERM unblocked in the main
    thread: a subprocess inherits an ignored SIGINT (and a blocked mask) from this process, and
    then neither a sweep nor a ROS node a test sends SIGINT to would see it. Something earlier in
    the run (a library's worker or executor set-up) can leave it ignored; a user's terminal never
    does, and the tests that send SIGINT are about what such a user sees."""
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.default_int_handler)
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    yield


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
