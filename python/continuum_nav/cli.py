"""The ``continuum-nav`` command line.

Commands:

``continuum-nav list``
    the built-in scenarios with their one-line descriptions.
``continuum-nav run NAME|FILE|CASE [--method guarded|electric|magnetic|none] [--seed N] [--set KEY=VALUE ...] [--out DIR] [--animate [--format auto|gif|mp4] [--fps F] [--speed S]] [--no-mcap] [--quiet]``
    simulate a built-in scenario (by name), a scenario file (.toml or .json) or a benchmark case
    (by id, ``<family>-<seed>-<index>``, regenerated), with scenario keys overridden by ``--set``
    (:mod:`continuum_nav.overrides`), and write its outputs
    (:func:`continuum_nav.outputs.write_run`) into DIR, by default
    ``./continuum-nav-out/<scenario name>[-<method>]``.
``continuum-nav demo [--out DIR] [--format auto|gif|mp4] [--fps F] [--speed S] [--quiet]``
    the chapter's magnetic-field scenarios (``paper-fig11-10``, ``paper-fig11-11``), end to end
    with animations, into ``DIR/<name>`` (default ``./continuum-nav-out/<name>``).
``continuum-nav validate FILE|NAME|CASE [--strict]``
    parse and validate a scenario file (or a built-in or benchmark case); prints ``OK``, a summary
    and warnings (:mod:`continuum_nav.scenario_checks`: unreachable goals, obstacles that start in
    collision), which do not change the exit status unless ``--strict`` (then status 2). ``run``
    prints the same warnings on stderr before it simulates.
``continuum-nav --version``
    the package version.
``continuum-nav bench ...``
    the benchmark suite (when :mod:`continuum_nav.bench` is available).
``continuum-nav ros navigator|sim [SCENARIO|FILE] [--ros-args ...]``
    the ROS 2 navigator node and a simulated robot node (extra ``[ros]``; :mod:`continuum_nav.ros`).
``continuum-nav view SCENARIO|FILE|RUN_DIR [--port P] [--host H]`` / ``continuum-nav view --bench DIR``
    interactive 3D view in the browser (:mod:`continuum_nav.view.command`; needs viser).

Exit status: 0 on success; 2 for a bad scenario file, scenario name or option (one line on
stderr naming the file, the key and what was expected; no traceback); 1 when a run or an output
writer fails.
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Optional, Sequence

import typer
from typer.core import TyperGroup

from . import scenarios, simulation
from .animation import cli_options as animation_cli_options
from .console import PROG, Fail, core_message, errors, one_line
from .loading import METHODS, load_scenario
from .loading import check_method as _check_method

# Usage errors and aborts: typer >= 0.20 vendors click (typer._click), older versions use click.
_USAGE_ERRORS: tuple[type[BaseException], ...] = (typer.TyperException,) if hasattr(typer, "TyperException") else ()
_ABORTS: tuple[type[BaseException], ...] = (typer.Abort,)
try:
    import click as _click

    _USAGE_ERRORS += (_click.ClickException,)
    _ABORTS += (_click.exceptions.Abort,)
except ImportError:  # pragma: no cover
    pass

__all__ = ["app", "main", "load_scenario"]

DEFAULT_OUT = Path("continuum-nav-out")
DEMO_SCENARIOS = ("paper-fig11-10", "paper-fig11-11")


def _plain_argument_names(cmd: Any) -> Any:
    """Help shows names, not Python types, in ``cmd`` and its subcommands: an argument by its
    metavar alone (``NAME|FILE|CASE``, not ``NAME|FILE|CASE <str>``, which newer typer versions
    print), an option without a metavar by its upper-case name (``--port PORT``, not ``--port
    <int>``)."""
    for p in getattr(cmd, "params", ()):
        kind = getattr(p, "param_type_name", "")
        if kind == "argument" and p.metavar and hasattr(p, "display_type_rich"):
            p.display_type_rich = lambda ctx: None
        elif (kind == "option" and p.metavar is None and not getattr(p, "is_flag", False)
              and not getattr(p, "count", False) and p.name):
            p.metavar = p.name.upper()
    for sub in (getattr(cmd, "commands", None) or {}).values():
        _plain_argument_names(sub)
    return cmd


class _OneLineErrors(TyperGroup):
    """A group whose usage errors (unknown option, missing argument, bad value) are printed as a
    single ``continuum-nav: error: ...`` line on stderr, exit status 2."""

    def get_command(self, ctx: Any, cmd_name: str) -> Any:
        return _plain_argument_names(super().get_command(ctx, cmd_name))

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True,
             windows_expand_args: bool = True, **extra: Any) -> Any:
        try:
            rv = super().main(args=args, prog_name=prog_name or PROG, complete_var=complete_var,
                              standalone_mode=False, windows_expand_args=windows_expand_args, **extra)
        except _USAGE_ERRORS as e:
            if not standalone_mode:
                raise
            code = int(getattr(e, "exit_code", 2))
            message = e.format_message() if hasattr(e, "format_message") else str(e)
            if type(e).__name__ == "NoArgsIsHelpError":  # bare `continuum-nav`: the help text
                typer.echo(message, err=True)
            else:
                typer.echo(f"{PROG}: error: {one_line(message)}", err=True)
            sys.exit(code)
        except _ABORTS:
            if not standalone_mode:
                raise
            typer.echo(f"{PROG}: aborted", err=True)
            sys.exit(1)
        if standalone_mode:
            sys.exit(rv if isinstance(rv, int) else 0)
        return rv


app = typer.Typer(
    cls=_OneLineErrors,
    # Plain help text: rich markup would swallow bracketed text such as "[m]" or "[navigator]".
    rich_markup_mode=None,
    name=PROG,
    help="Reactive navigation of a multi-segment tendon-driven continuum robot among obstacles.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


# --------------------------------------------------------------------------------------------
# helpers
# --------------------------------------------------------------------------------------------


def _print_warnings(scenario: Any, label: str) -> int:
    """Prints the scenario's warnings (:func:`continuum_nav.scenario_checks.scenario_warnings`:
    unreachable goals, obstacles in collision at the start) on stderr; returns their number."""
    from .scenario_checks import scenario_warnings

    warnings = scenario_warnings(scenario)
    for warning in warnings:
        typer.echo(f"{PROG}: warning: {label}: {warning}", err=True)
    return len(warnings)


def _safe_name(name: str) -> str:
    keep = "".join(c if (c.isalnum() or c in "-_.") else "-" for c in name.strip())
    return keep.strip(".") or "run"


def _fmt(v: Any, scale: float = 1.0, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "-"
    if isinstance(v, bool) or type(v).__name__ in ("bool_", "bool"):
        return "yes" if v else "no"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if f != f:
        return "-"
    if f in (float("inf"), float("-inf")):
        return "never" if unit == "s" else ("inf" if f > 0 else "-inf")
    s = f"{f * scale:.{digits}g}"
    return f"{s} {unit}".strip()


_SUMMARY_ROWS = (
    ("collided", "collided", 1.0, "", 3),
    ("min_clearance", "min clearance", 1e3, "mm", 3),
    ("reached", "reached goal", 1.0, "", 3),
    ("held", "held goal", 1.0, "", 3),
    ("success", "success (reached, held, no collision)", 1.0, "", 3),
    ("time_to_goal", "time to goal", 1.0, "s", 4),
    ("final_tip_error", "final tip error", 1e3, "mm", 3),
    ("tip_rmse", "tip RMSE (estimate)", 1e3, "mm", 3),
    ("backbone_rmse", "backbone RMSE (estimate)", 1e3, "mm", 3),
    ("max_length_change", "max length change", 1e3, "mm", 3),
    ("path_length", "tip path length", 1e3, "mm", 4),
    ("ready_time", "estimator ready at", 1.0, "s", 3),
    ("us_per_tick", "compute per tick", 1.0, "us", 3),
    ("ticks", "ticks", 1.0, "", 10),
)


class _Reporter:
    """Console output (stdout) and a progress bar (stderr), all silent with ``quiet``."""

    def __init__(self, quiet: bool):
        from rich.console import Console

        self.quiet = quiet
        self.out = Console(highlight=False, quiet=quiet)
        self.err = Console(stderr=True, highlight=False, quiet=quiet)

    @contextmanager
    def progress(self, total: int) -> Iterator[Any]:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

        prog = Progress(SpinnerColumn(), TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                        TimeElapsedColumn(), console=self.err, transient=True,
                        disable=self.quiet or not self.err.is_terminal)
        with prog:
            yield _Steps(prog, prog.add_task("starting", total=total))

    def summary(self, result: Any, label: str, files: dict[str, Path], out_dir: Path) -> None:
        if self.quiet:
            return
        from rich.table import Table

        m = dict(result.metrics)  # reached / held / success: the Rust metrics' one definition
        from rich.text import Text

        self.out.print(Text.assemble((label, "bold"), f": method {result.method}, seed {result.seed}"), soft_wrap=True)
        table = Table(show_header=False, box=None, pad_edge=False)
        table.add_column("metric", style="bold")
        table.add_column("value")
        for key, text, scale, unit, digits in _SUMMARY_ROWS:
            if key in m:
                table.add_row(text, _fmt(m[key], scale, unit, digits))
        self.out.print(table)
        self.out.print(f"outputs in {out_dir}:", markup=False, soft_wrap=True)
        for path in files.values():
            self.out.print(f"  {path.name}", markup=False, soft_wrap=True)


class _Steps:
    """Advances a rich progress task; also the ``progress`` callback of write_run."""

    def __init__(self, prog: Any, task: Any):
        self.prog, self.task, self.base = prog, task, 0

    def start(self, description: str) -> None:
        self.prog.update(self.task, description=description)

    def advance(self) -> None:
        self.base += 1
        self.prog.update(self.task, completed=self.base)

    def __call__(self, description: str, done: int, total: int) -> None:  # write_run's progress
        self.prog.update(self.task, description=description, completed=self.base + done)


def _run_one(scenario: Any, label: str, method: Optional[str], seed: Optional[int], out_dir: Path,
             animate: bool, mcap: bool, rep: _Reporter, anim: Optional[dict[str, Any]] = None) -> None:
    from .outputs import planned_outputs, write_run

    anim = dict(anim or {})
    fmt = anim.pop("format", "auto")
    try:
        names = planned_outputs(animate=animate, mcap=mcap, animation_format=fmt)
    except ValueError as e:
        raise Fail(f"--{e}")
    with rep.progress(1 + len(names)) as steps:
        steps.start(f"simulating {label}")
        try:
            kwargs: dict[str, Any] = {"method": method}
            if seed is not None:
                kwargs["seed"] = seed
            else:
                kwargs["seed"] = int(scenario.to_dict().get("seed", 0) or 0)
            result = simulation.simulate(scenario, **kwargs)
        except ValueError as e:
            raise Fail(f"{label}: {core_message(e)}")
        except Exception as e:  # a failure of the run itself
            raise Fail(f"{label}: simulation failed: {one_line(str(e)) or type(e).__name__}", code=1)
        steps.advance()
        try:
            files = write_run(result, out_dir, animate=animate, mcap=mcap, progress=steps,
                              animation_format=fmt, animation_options=anim)
        except Exception as e:
            raise Fail(f"{out_dir}: writing the outputs failed ({type(e).__name__}: {one_line(str(e))}); "
                        "nothing was written there", code=1)
    rep.summary(result, label, files, out_dir)


# --------------------------------------------------------------------------------------------
# commands
# --------------------------------------------------------------------------------------------


def _print_version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"{PROG} {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(False, "--version", callback=_print_version, is_eager=True,
                                 help="Print the version and exit."),
) -> None:
    """Reactive navigation of a multi-segment tendon-driven continuum robot among obstacles."""


@app.command("list")
def list_command() -> None:
    """List the built-in scenarios."""
    with errors():
        from rich.console import Console
        from rich.table import Table

        table = Table(title="built-in scenarios", title_justify="left")
        table.add_column("name", style="bold", no_wrap=True)
        table.add_column("description")
        for name in scenarios.names():
            desc = (scenarios.get(name).description or "").strip().splitlines()
            table.add_row(name, desc[0] if desc else "")
        Console(highlight=False).print(table)


@app.command("run")
def run_command(
    scenario: str = typer.Argument(..., metavar="NAME|FILE|CASE",
                                   help="A built-in scenario name (see `list`), a .toml or .json file, or a benchmark case id such as head-on-0-0000."),
    method: Optional[str] = typer.Option(None, "--method", "-m", metavar="|".join(METHODS),
                                         help="Navigation method (default: the scenario's)."),
    seed: Optional[int] = typer.Option(None, "--seed", "-s", min=0, metavar="N", help="Noise seed (default: the scenario's)."),
    set_: Optional[list[str]] = typer.Option(
        None, "--set", metavar="KEY=VALUE",
        help="Override a scenario key (dotted, e.g. navigator.gain=2 or goals[0].position=[0.05,0,0.25]); VALUE is JSON or a bare word; repeatable."),
    out: Optional[Path] = typer.Option(None, "--out", "-o", metavar="DIR",
                                       help="Output folder (default: ./continuum-nav-out/NAME or NAME-METHOD)."),
    animate: bool = typer.Option(False, "--animate", help="Also write an animation, real time by default: animation.mp4 when ffmpeg is found, else animation.gif (see --format)."),
    anim_format: str = typer.Option("auto", "--format", metavar="auto|gif|mp4",
                                    help="Animation format: auto (MP4 when ffmpeg is on PATH or imageio-ffmpeg is installed, else GIF), gif or mp4."),
    fps: Optional[float] = typer.Option(None, "--fps", metavar="F", help="Animation frames per second (default: 10 for GIF, 25 for MP4)."),
    speed: float = typer.Option(1.0, "--speed", metavar="S", help="Animation playback speed: run seconds per second (1 = real time)."),
    size: Optional[str] = typer.Option(None, "--size", metavar="WxH", help="Animation frame size in pixels, e.g. 1920x1080 (default: fitted to the scene, about 460x390)."),
    dpi: Optional[float] = typer.Option(None, "--dpi", metavar="D", help="Animation pixels per inch: text and lines grow with it (default 80; with --size, the height / 5)."),
    no_mcap: bool = typer.Option(False, "--no-mcap", help="Skip run.mcap."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
) -> None:
    """Simulate a scenario and write its metrics, trajectory, figures and recordings."""
    with errors():
        m = _check_method(method)
        sc, label = load_scenario(scenario)
        if set_:
            from .overrides import OverrideError, apply_overrides

            try:
                sc = apply_overrides(sc, set_)
            except OverrideError as e:
                raise Fail(f"{label}: {e}")
        if not quiet:
            _print_warnings(sc, label)
        if out is None:
            base = sc.name or Path(scenario).stem
            out = DEFAULT_OUT / (_safe_name(base) + (f"-{m}" if m else ""))
        anim = _animation_options(anim_format, fps, speed)
        try:  # --size / --dpi: checked and parsed by the animation module
            anim.update(animation_cli_options(size, dpi))
        except ValueError as e:
            raise Fail(str(e)) from None
        _run_one(sc, label, m, seed, out, animate, not no_mcap, _Reporter(quiet), anim)


def _animation_options(fmt: str, fps: Optional[float], speed: float) -> dict[str, Any]:
    if fps is not None and not (fps > 0 and fps < float("inf")):
        raise Fail(f"--fps: expected a positive number, got {fps:g}")
    if not (speed > 0 and speed < float("inf")):
        raise Fail(f"--speed: expected a positive number, got {speed:g}")
    return {"format": fmt, "fps": fps, "speed": speed}


@app.command("demo")
def demo_command(
    out: Optional[Path] = typer.Option(None, "--out", "-o", metavar="DIR", help="Parent folder (default: ./continuum-nav-out)."),
    anim_format: str = typer.Option("auto", "--format", metavar="auto|gif|mp4",
                                    help="Animation format: auto (MP4 when ffmpeg is found, else GIF), gif or mp4."),
    fps: Optional[float] = typer.Option(None, "--fps", metavar="F", help="Animation frames per second (default: 10 for GIF, 25 for MP4)."),
    speed: float = typer.Option(1.0, "--speed", metavar="S", help="Animation playback speed: run seconds per second (1 = real time)."),
    quiet: bool = typer.Option(False, "--quiet", "-q", help="Print nothing but errors."),
) -> None:
    """Run the chapter's magnetic-field scenarios (Figs 11.10, 11.11) end to end, with animations."""
    with errors():
        rep = _Reporter(quiet)
        parent = out if out is not None else DEFAULT_OUT
        anim = _animation_options(anim_format, fps, speed)
        for name in DEMO_SCENARIOS:
            sc, label = load_scenario(name)
            _run_one(sc, label, None, None, parent / name, True, True, rep, anim)


@app.command("validate")
def validate_command(
    file: str = typer.Argument(..., metavar="FILE|NAME|CASE",
                               help="Scenario file (.toml or .json), built-in scenario name or benchmark case id."),
    strict: bool = typer.Option(False, "--strict", help="Treat warnings as errors: exit status 2 when there is any."),
) -> None:
    """Parse and validate a scenario; warn about unreachable goals and obstacles in collision at the start."""
    with errors():
        spec = file
        sc, _ = load_scenario(spec)
        try:
            robot = sc.robot()
        except ValueError as e:
            raise Fail(f"{spec}: {core_message(e)}")
        d = sc.to_dict()
        n_obs = len(d.get("obstacles") or [])
        n_goals = len(d.get("goals") or [])
        method = (d.get("navigator") or {}).get("method", "magnetic")
        typer.echo(f"OK {spec}: scenario {sc.name!r}" + (f" - {sc.description.strip().splitlines()[0]}" if sc.description.strip() else ""))
        typer.echo(f"   {robot.n_segments} segments, {n_obs} obstacle{'s' * (n_obs != 1)}, {n_goals} goal{'s' * (n_goals != 1)}, "
                   f"method {method}, dt {sc.dt:g} s, duration {sc.duration:g} s")
        n_warnings = _print_warnings(sc, spec)
        if strict and n_warnings:
            raise Fail(f"{spec}: {n_warnings} warning{'s' * (n_warnings != 1)} (--strict): change the scenario as they say, "
                       "or drop --strict")


bench_command: Optional[Callable[..., Any]]
try:  # the benchmark command lives in its own subpackage
    from .bench.cli import bench_command as _bench
except ImportError:  # pragma: no cover - optional
    bench_command = None
else:
    bench_command = _bench
    app.command("bench")(_bench)

# The ROS 2 nodes (extra [ros]): `continuum-nav ros navigator|sim`; rclpy loads only when one runs.
from .ros.cli import ros_app as _ros_app  # noqa: E402

app.add_typer(_ros_app, name="ros")


view_command: Optional[Callable[..., Any]]
try:  # the 3D view lives in its own subpackage (viser is imported only when it runs)
    from .view.command import view_command as _view
except ImportError:  # pragma: no cover - optional
    view_command = None
else:
    view_command = _view
    app.command("view")(_view)


def main() -> None:
    """Entry point of the ``continuum-nav`` console script."""
    app(prog_name=PROG)


if __name__ == "__main__":  # pragma: no cover
    main()
