"""``continuum-nav ros navigator|sim``: the typer sub-app that runs the two nodes.

Everything from ``--ros-args`` on goes to rclpy untouched (``-p`` parameters, ``-r`` remappings,
``--params-file``, ``--log-level``); the options of these commands come before it. Errors in the
scenario, the parameters or the ROS arguments are one line on stderr, exit status 2.
"""

from __future__ import annotations

import json
import math
import sys
import time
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


def _start(node_name: str, ros_args: list[str], scenario: Any, network: bool = False,
           own_signals: bool = False, lifecycle: bool = False) -> tuple[Any, Any, dict[str, Any], Any]:
    """rclpy up, node created, parameters applied -> (rclpy, node, node settings, scenario).

    ``network``: leave Fast DDS its defaults instead of the localhost profile (:mod:`.dds`).
    ``own_signals``: rclpy installs no SIGINT/SIGTERM handler (the caller does, so that it can
    still publish after a signal: rclpy's handler shuts the context down first).
    ``lifecycle``: the node is a :class:`~.lifecycle.NavigatorLifecycle` of ``scenario``
    (its configure reads the parameters again)."""
    from .dds import select_profile
    from .env import RosUnavailable, ensure_ros_environment

    try:
        select_profile(network)
    except ValueError as e:
        raise _fail(str(e))
    try:
        ensure_ros_environment()  # may re-execute this process once (LD_LIBRARY_PATH)
        import rclpy
        from rclpy.node import Node
        from rclpy.signals import SignalHandlerOptions
    except (RosUnavailable, ImportError) as e:
        raise _fail(" ".join(str(e).split()), 1)
    from .params import OverrideError, apply_overrides, split_parameters

    try:
        rclpy.init(args=["continuum-nav", *ros_args],
                   signal_handler_options=SignalHandlerOptions.NO if own_signals else None)
    except Exception as e:  # rclpy's RCLError: a malformed --ros-args rule
        msg = " ".join(str(e).split())
        raise _fail(f"--ros-args: {msg.split(', at ')[0]}")
    node: Any
    if lifecycle:
        from .lifecycle import NavigatorLifecycle

        node = NavigatorLifecycle(node_name, scenario=scenario, allow_undeclared_parameters=True,
                                  automatically_declare_parameters_from_overrides=True)
    else:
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


#: Executors the nodes can run on (``--executor``); the default is the fastest measured by
#: benches/bench_ros.py (docs/ros.md "Real time").
EXECUTORS = ("single", "events")
DEFAULT_EXECUTOR = "single"


def make_executor(kind: str = DEFAULT_EXECUTOR) -> Any:
    """``single``: rclpy's SingleThreadedExecutor; ``events``: its EventsExecutor (experimental,
    C++ event queue)."""
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor()
    if kind != "single":
        raise ValueError(f"--executor: expected one of {', '.join(EXECUTORS)}, got {kind!r}")
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor()


#: Seconds the navigator keeps spinning after ``shutdown`` (its reply, acknowledged by DDS).
LINGER = 1.0


class _Stop:
    """SIGINT/SIGTERM -> a flag the spin loop polls (the handler itself only sets it)."""

    def __init__(self) -> None:
        import signal

        self.signal: int | None = None
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._set)

    def _set(self, signum: int, _frame: Any) -> None:
        self.signal = signum


def _spin_navigator(rclpy: Any, node: Any, executor_kind: str) -> None:
    """Spins until SIGINT/SIGTERM, an error or the lifecycle's ``finalized``; zero rates go out
    before the node goes (while it is configured; ``shutdown`` sent them already)."""
    from rclpy.executors import ExternalShutdownException

    import gc

    stop = _Stop()
    executor = make_executor(executor_kind)
    executor.add_node(node)
    gc.collect()
    gc.freeze()  # what start-up made lives for the run: out of the collector's scans (short pauses)
    try:
        while stop.signal is None and rclpy.ok() and node.state_label != "finalized":
            executor.spin_once(timeout_sec=0.1)  # returns at least every 0.1 s to see the flag
        if node.state_label == "finalized":  # the change_state reply still has to reach its caller
            end = time.monotonic() + LINGER
            while time.monotonic() < end and stop.signal is None and rclpy.ok():
                executor.spin_once(timeout_sec=0.05)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        try:
            if node.nav is not None:
                node.nav.stop()
                node.get_logger().info("stopped: zero rates sent")
        except Exception as e:  # noqa: BLE001 - the context may be gone already
            typer.echo(f"continuum-nav: could not send zero rates on exit ({type(e).__name__}: {e})", err=True)
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


_NETWORK_HELP = ("Let DDS use every network interface (Fast DDS's defaults); without it the nodes load a "
                 "localhost-only profile (also: CONTINUUM_NAV_DDS=network).")
_EXECUTOR_HELP = "rclpy executor: single (SingleThreadedExecutor) or events (EventsExecutor)."
_REALTIME_HELP = ("Run the node (executor and DDS threads) on SCHED_FIFO at this priority, 1..99 (ros2_control uses 50; "
                  "docs/ros.md \"Real time\"); not permitted: a one-line warning, default scheduling. "
                  "Default: 50 on a PREEMPT_RT kernel, else the default scheduler; 0: the default scheduler.")
_CPU_HELP = "Pin the node (executor and DDS threads) to this CPU."
_MANAGED_HELP = ("Start unconfigured and wait for the lifecycle services (change_state: configure, activate, ...); "
                 "without it the node configures and activates itself.")


def _realtime(priority: Optional[int], cpu: Optional[int]) -> None:
    """--realtime/--cpu checked and applied before rclpy starts (its threads inherit them)."""
    from .realtime import apply, check, default_priority

    try:
        check(priority, cpu)
    except ValueError as e:
        raise _fail(str(e))
    for line in apply(default_priority(priority), cpu):
        typer.echo(f"continuum-nav: warning: {line}", err=True)


@ros_app.command("navigator", context_settings=_CTX)
def navigator_command(
    ctx: typer.Context,
    scenario: Optional[str] = typer.Argument(None, metavar="[SCENARIO|FILE]",
                                             help="Robot, estimator and navigator settings: a built-in scenario or a .toml file."),
    network: bool = typer.Option(False, "--network", help=_NETWORK_HELP),
    executor: str = typer.Option(DEFAULT_EXECUTOR, "--executor", help=_EXECUTOR_HELP),
    realtime: Optional[int] = typer.Option(None, "--realtime", metavar="PRIORITY", help=_REALTIME_HELP),
    cpu: Optional[int] = typer.Option(None, "--cpu", metavar="N", help=_CPU_HELP),
    managed: bool = typer.Option(False, "--managed", help=_MANAGED_HELP),
) -> None:
    """Run the live navigator node `continuum_nav` (parameters: -p KEY:=VALUE after --ros-args)."""
    spec, ros_args = _split(scenario, ctx.args)
    if executor not in EXECUTORS:
        raise _fail(f"--executor: expected one of {', '.join(EXECUTORS)}, got {executor!r}")
    sc = _scenario(spec)
    _realtime(realtime, cpu)
    rclpy, node, _settings, sc = _start("continuum_nav", ros_args, sc, network=network, own_signals=True, lifecycle=True)
    from rclpy.lifecycle import TransitionCallbackReturn

    from .realtime import describe

    log = node.get_logger()
    if managed:
        log.info(f"{describe()}; unconfigured: waiting for change_state (configure, then activate)")
    else:  # unmanaged: configure and activate now; a configure that fails is the one-line error
        if node.trigger_configure() != TransitionCallbackReturn.SUCCESS:
            node.destroy_node()
            rclpy.try_shutdown()
            raise _fail(node.error or "configure failed")
        node.trigger_activate()
        log.info(f"{describe()}; waiting for tip_sensors")
    _spin_navigator(rclpy, node, executor)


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
    network: bool = typer.Option(False, "--network", help=_NETWORK_HELP),
    executor: str = typer.Option(DEFAULT_EXECUTOR, "--executor",
                                 help=_EXECUTOR_HELP + " thread: the executor spins in a thread of its own, "
                                      "the tick loop waits on an event."),
    realtime: Optional[int] = typer.Option(None, "--realtime", metavar="PRIORITY", help=_REALTIME_HELP),
    cpu: Optional[int] = typer.Option(None, "--cpu", metavar="N", help=_CPU_HELP),
) -> None:
    """Run the simulated robot node `continuum_nav_sim` (plant, sensors, obstacles, goals)."""
    spec, ros_args = _split(scenario, ctx.args)
    if executor not in EXECUTORS + ("thread",):
        raise _fail(f"--executor: expected one of {', '.join(EXECUTORS + ('thread',))}, got {executor!r}")
    sc = _scenario(spec)
    _realtime(realtime, cpu)
    rclpy, node, settings, sc = _start("continuum_nav_sim", ros_args, sc, network=network)
    from rclpy.executors import ExternalShutdownException

    from .realtime import describe
    from .sim_node import SimNode
    from .world import World

    if duration is not None and duration != sc.duration:  # the session ends at the scenario's duration
        from .params import OverrideError, apply_overrides

        try:
            sc = apply_overrides(sc, {"duration": float(duration)})
        except OverrideError as e:
            node.destroy_node()
            rclpy.try_shutdown()
            raise _fail(f"--duration: {e}")
    world = World(sc, seed=seed, record=mcap is not None)
    sim = SimNode(node, world, frame_id=settings["frame_id"], publish_every=settings["publish_every"])
    ex = make_executor("single" if executor == "thread" else executor)
    ex.add_node(node)
    secs = sc.duration if duration is None else duration
    ticks = int(round(secs / sc.dt)) + 1
    log = node.get_logger()
    try:
        if not sim.wait_for_navigator(ex, wait):
            log.warning(f"no navigator after {wait:g} s (nothing answers tendon_rates); running anyway")
        log.info(f"scenario {sc.name or '(unnamed)'}: {ticks} ticks of {sc.dt:g} s at "
                 + ("lockstep" if rate <= 0 else f"{rate:g}x real time"))
        metrics = sim.run(ex, ticks, rate=rate, answer_timeout=answer_timeout, threaded=executor == "thread")
        metrics["executor"] = executor
        metrics["scheduling"] = describe()
    except (KeyboardInterrupt, ExternalShutdownException):
        typer.echo("continuum-nav: interrupted", err=True)
        raise typer.Exit(130)
    finally:
        ex.shutdown()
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
