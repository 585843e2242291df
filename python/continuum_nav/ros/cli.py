"""``continuum-nav ros navigator|sim``: the typer sub-app that runs the two nodes.

Everything from ``--ros-args`` on goes to rclpy untouched (``-p`` parameters, ``-r`` remappings,
``--params-file``, ``--log-level``); the options of these commands come before it. Errors in the
scenario, the parameters or the ROS arguments are one line on stderr, exit status 2.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path
from typing import Any, Optional

import typer

__all__ = ["ros_app"]

ros_app = typer.Typer(
    name="ros",
    help="ROS 2 nodes: the live navigator and a simulated robot (extra `ros`).",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

_CTX = {"allow_extra_args": True, "ignore_unknown_options": True}
#: Scenario when none is named: the default robot, holding its straight pose until a goal comes.
_DEFAULT_SCENARIO = {"name": "default", "goals": [{"position": [0.0, 0.0, 0.3]}]}


def _fail(message: str, code: int = 2) -> typer.Exit:
    typer.echo(f"continuum-nav: error: {message}", err=True)
    return typer.Exit(code)


def _split(scenario: Optional[str], extra: list[str]) -> tuple[Optional[str], list[str]]:
    """(scenario spec, ROS arguments) from the positional argument and click's leftovers."""
    args = ([scenario] if scenario is not None else []) + list(extra)
    if "--ros-args" in args:
        i = args.index("--ros-args")
        before, ros = args[:i], args[i:]
    else:
        before, ros = args, []
    if len(before) > 1:
        raise _fail(f"unexpected argument {before[1]!r} (ROS arguments go after --ros-args)")
    return (before[0] if before else None), ros


def _scenario(spec: Optional[str]) -> Any:
    from ..loading import load_scenario
    from ..console import Fail as _Fail

    if spec is None:
        import continuum_nav as cn

        return cn.Scenario.from_dict(_DEFAULT_SCENARIO)
    try:
        return load_scenario(spec)[0]
    except _Fail as e:
        raise _fail(str(e), e.code)


def _start(node_name: str, ros_args: list[str], scenario: Any) -> tuple[Any, Any, dict[str, Any], Any]:
    """rclpy up, node created, parameters applied -> (rclpy, node, node settings, scenario)."""
    from .env import RosUnavailable, ensure_ros_environment

    try:
        ensure_ros_environment()  # may re-execute this process once (LD_LIBRARY_PATH)
        import rclpy
        from rclpy.node import Node
    except (RosUnavailable, ImportError) as e:
        raise _fail(" ".join(str(e).split()), 1)
    from .params import OverrideError, apply_overrides, split_parameters

    try:
        rclpy.init(args=["continuum-nav", *ros_args])
    except Exception as e:  # rclpy's RCLError: a malformed --ros-args rule
        msg = " ".join(str(e).split())
        raise _fail(f"--ros-args: {msg.split(', at ')[0]}")
    node = Node(node_name, allow_undeclared_parameters=True, automatically_declare_parameters_from_overrides=True)
    declared: dict[str, Any] = node.get_parameters_by_prefix("")  # name -> rclpy Parameter
    params = {name: p.value for name, p in declared.items()}
    try:
        settings, overrides = split_parameters(params)
        scenario = apply_overrides(scenario, overrides)
    except OverrideError as e:
        node.destroy_node()
        rclpy.try_shutdown()
        raise _fail(str(e))
    return rclpy, node, settings, scenario


def make_executor() -> Any:
    """A SingleThreadedExecutor (rclpy's experimental EventsExecutor delivered no callbacks to
    these nodes with the Jazzy wheels, so it is not used)."""
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


def _spin_forever(rclpy: Any, node: Any) -> None:
    from rclpy.executors import ExternalShutdownException

    executor = make_executor()
    executor.add_node(node)
    try:
        executor.spin()
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


@ros_app.command("navigator", context_settings=_CTX)
def navigator_command(
    ctx: typer.Context,
    scenario: Optional[str] = typer.Argument(None, metavar="[SCENARIO|FILE]",
                                             help="Robot, estimator and navigator settings: a built-in scenario or a .toml file."),
) -> None:
    """Run the live navigator node `continuum_nav` (parameters: -p KEY:=VALUE after --ros-args)."""
    spec, ros_args = _split(scenario, ctx.args)
    sc = _scenario(spec)
    rclpy, node, settings, sc = _start("continuum_nav", ros_args, sc)
    from .navigator_node import NavigatorNode

    try:
        nav = NavigatorNode(node, sc, frame_id=settings["frame_id"], publish_every=settings["publish_every"])
    except ValueError as e:
        node.destroy_node()
        rclpy.try_shutdown()
        raise _fail(" ".join(str(e).split()))
    node.get_logger().info(f"scenario {sc.name or '(unnamed)'}: {nav.n} segments, method {nav.nav.method}, dt {sc.dt:g} s; "
                           "waiting for tip_sensors")
    _spin_forever(rclpy, node)


@ros_app.command("sim", context_settings=_CTX)
def sim_command(
    ctx: typer.Context,
    scenario: Optional[str] = typer.Argument(None, metavar="[SCENARIO|FILE]", help="A built-in scenario or a .toml file."),
    rate: float = typer.Option(1.0, "--rate", min=0.0, help="Speed as a multiple of real time; 0: lockstep (each tick waits for its answer)."),
    duration: Optional[float] = typer.Option(None, "--duration", min=0.0, help="Simulated seconds (default: the scenario's)."),
    seed: Optional[int] = typer.Option(None, "--seed", min=0, help="Sensor noise seed (default: the scenario's)."),
    metrics_out: Optional[Path] = typer.Option(None, "--metrics-out", help="Write the run's metrics (JSON) here."),
    mcap: Optional[Path] = typer.Option(None, "--mcap", help="Write the run's MCAP log (as `run` writes it) here."),
    wait: float = typer.Option(10.0, "--wait", min=0.0, help="Seconds to wait for a navigator before starting."),
    answer_timeout: float = typer.Option(0.5, "--answer-timeout", min=0.001, help="Lockstep: seconds a tick waits for its answer."),
    quiet: bool = typer.Option(False, "--quiet", help="No summary on stdout."),
) -> None:
    """Run the simulated robot node `continuum_nav_sim` (plant, sensors, obstacles, goals)."""
    spec, ros_args = _split(scenario, ctx.args)
    sc = _scenario(spec)
    rclpy, node, settings, sc = _start("continuum_nav_sim", ros_args, sc)
    from rclpy.executors import ExternalShutdownException

    from .sim_node import SimNode
    from .world import World

    world = World(sc, seed=seed, record=mcap is not None)
    sim = SimNode(node, world, frame_id=settings["frame_id"], publish_every=settings["publish_every"])
    executor = make_executor()
    executor.add_node(node)
    secs = sc.duration if duration is None else duration
    ticks = int(round(secs / sc.dt)) + 1
    log = node.get_logger()
    try:
        if not sim.wait_for_navigator(executor, wait):
            log.warning(f"no navigator after {wait:g} s (nothing answers tendon_rates); running anyway")
        log.info(f"scenario {sc.name or '(unnamed)'}: {ticks} ticks of {sc.dt:g} s at "
                 + ("lockstep" if rate <= 0 else f"{rate:g}x real time"))
        metrics = sim.run(executor, ticks, rate=rate, answer_timeout=answer_timeout)
    except (KeyboardInterrupt, ExternalShutdownException):
        typer.echo("continuum-nav: interrupted", err=True)
        raise typer.Exit(130)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    metrics["scenario"] = sc.name
    if metrics_out is not None:
        metrics_out.parent.mkdir(parents=True, exist_ok=True)
        metrics_out.write_text(json.dumps(metrics, indent=2, default=_json_default) + "\n")
    if mcap is not None:
        from ..mcaplog import write_mcap

        mcap.parent.mkdir(parents=True, exist_ok=True)
        write_mcap(sim.result(), mcap)
    if not quiet:
        lat = metrics["latency_ms"]
        typer.echo(f"{sc.name or 'scenario'}: {metrics['ticks']} ticks, reached {metrics['reached']}, collided "
                   f"{metrics['collided']}, min clearance {metrics['min_clearance'] * 1e3:.2f} mm, final tip error "
                   f"{metrics['final_tip_error'] * 1e3:.2f} mm, missed commands {metrics['missed_commands']}, "
                   f"{metrics['tick_rate_hz']:.0f} ticks/s, answer latency median "
                   f"{_ms(lat['median'])} p99 {_ms(lat['p99'])}")


def _ms(v: Optional[float]) -> str:
    return "-" if v is None else f"{v:.3f} ms"


def _json_default(v: Any) -> Any:
    if isinstance(v, (float,)) and not math.isfinite(v):
        return None
    if hasattr(v, "item"):
        return v.item()
    raise TypeError(f"not JSON serialisable: {type(v).__name__}")


if __name__ == "__main__":  # pragma: no cover
    ros_app(prog_name="continuum-nav ros")
    sys.exit(0)
