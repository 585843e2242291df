"""ROS parameters as scenario overrides: ``-p navigator.gain:=2.0`` sets ``[navigator] gain``.

A parameter's name is the dotted path of a scenario key (``dt``, ``sensor.noise``,
``estimator.threshold``, ``robot.segments``, ``initial.q``, ...). List-of-table keys (``goals``,
``obstacles``) take a JSON string: ``-p goals:='[{"position": [0.05, 0.0, 0.25]}]'``. Each
override is applied to the scenario dict (``Scenario.to_dict``) and validated by the Rust scenario
parser (``Scenario.from_dict``), one at a time, so that the one-line error names the parameter
that broke it. A few names are the node's own settings, not scenario keys (:data:`NODE_PARAMETERS`).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any, Mapping

__all__ = ["NODE_PARAMETERS", "OverrideError", "apply_overrides", "check_cameras", "check_goal", "split_parameters"]

#: Parameters of the node itself, with their defaults; everything else is a scenario key.
NODE_PARAMETERS: dict[str, Any] = {
    "frame_id": "world",      # the frame every message is in (tip readings, obstacles, goal)
    "publish_every": 5,       # backbone, shape and status every this many ticks (the reply is every tick)
    "goal": None,             # [x, y, z] tip goal [m] (the navigator; default: the scenario's first)
    "watchdog_timeout": None,  # seconds without tip readings before zero rates (navigator; default 10 dt; 0: off)
    "cameras": ("camera",),   # depth cameras' topic namespaces, one map slot each (navigator)
    "camera_sync_timeout": 0.1,  # seconds a held depth image waits for the other cameras' (navigator)
}
#: A camera's topic namespace: ROS name tokens joined by "/", absolute or relative.
_NAMESPACE = re.compile(r"/?[A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*")
#: Parameters that rclpy declares by itself.
_RCLPY_PARAMETERS = ("use_sim_time", "start_type_description_service")
_RCLPY_PREFIXES = ("qos_overrides.",)


class OverrideError(ValueError):
    """A parameter that is not a scenario key, or a value the scenario rejects (one line)."""


def split_parameters(params: Mapping[str, Any], defaults: Mapping[str, Any] | None = None) -> tuple[dict[str, Any], dict[str, Any]]:
    """ROS parameters (name -> value) -> (node settings with defaults filled, scenario overrides).

    rclpy's own parameters are dropped; ``defaults`` (e.g. the running node's settings) replace
    :data:`NODE_PARAMETERS`'s.

    Raises:
        OverrideError: a node setting of the wrong kind (one line naming it).
    """
    node = {**NODE_PARAMETERS, **(defaults or {})}
    overrides: dict[str, Any] = {}
    for name, value in params.items():
        if name in _RCLPY_PARAMETERS or name.startswith(_RCLPY_PREFIXES):
            continue
        if name in NODE_PARAMETERS:
            node[name] = value
        else:
            overrides[name] = value
    if not isinstance(node["frame_id"], str) or not node["frame_id"].strip("/"):
        raise OverrideError(f"parameter frame_id: expected a frame name, got {node['frame_id']!r}")
    node["frame_id"] = node["frame_id"].strip("/")
    pe = node["publish_every"]
    if isinstance(pe, bool) or not isinstance(pe, int) or pe < 0:
        raise OverrideError(f"parameter publish_every: expected a tick count >= 0 (0: never), got {pe!r}")
    if node["goal"] is not None:
        node["goal"] = check_goal(node["goal"])
    wd = node["watchdog_timeout"]
    if wd is not None and (isinstance(wd, bool) or not isinstance(wd, (int, float)) or not math.isfinite(wd) or wd < 0):
        raise OverrideError(f"parameter watchdog_timeout: expected seconds >= 0 (0: off), got {wd!r}")
    node["cameras"] = check_cameras(node["cameras"])
    st = node["camera_sync_timeout"]
    if isinstance(st, bool) or not isinstance(st, (int, float)) or not (math.isfinite(st) and st > 0):
        raise OverrideError(f"parameter camera_sync_timeout: expected seconds > 0, got {st!r}")
    node["camera_sync_timeout"] = float(st)
    return node, overrides


def check_cameras(value: Any) -> list[str]:
    """The ``cameras`` parameter -> the cameras' topic namespaces, in slot order.

    Raises:
        OverrideError: not a non-empty list of distinct namespaces.
    """
    names = list(value) if isinstance(value, (list, tuple)) else None
    if not names or not all(isinstance(n, str) and _NAMESPACE.fullmatch(n) for n in names) or len(set(names)) != len(names):
        raise OverrideError("parameter cameras: expected a list of distinct topic namespaces, one per depth camera "
                            f"(cameras:=\"[front, side]\"), got {value!r}")
    return names


def check_goal(value: Any) -> list[float]:
    """The ``goal`` parameter -> [x, y, z] floats [m] (the core checks its range when it is set).

    Raises:
        OverrideError: not three finite numbers.
    """
    try:
        g = [float(v) for v in value]
    except (TypeError, ValueError):
        g = []
    if isinstance(value, (str, bytes)) or len(g) != 3 or not all(math.isfinite(v) for v in g):
        raise OverrideError(f"parameter goal: expected three finite numbers [x, y, z] in m "
                            f"(goal:=[0.05,0.0,0.25]), got {value!r}")
    return g


def _clean(message: str) -> str:
    msg = " ".join(str(message).split())
    msg = msg[len("scenario: "):] if msg.startswith("scenario: ") else msg
    return re.sub(r" at line \d+ column \d+$", "", msg)


def _set(d: dict[str, Any], name: str, value: Any) -> None:
    parts = name.split(".")
    node: Any = d
    for k, part in enumerate(parts[:-1]):
        nxt = node.get(part)
        if nxt is None:
            nxt = node[part] = {}
        if not isinstance(nxt, dict):
            raise OverrideError(f"parameter {name}: {'.'.join(parts[:k + 1])} is not a table of the scenario")
        node = nxt
    leaf = parts[-1]
    if isinstance(value, str) and (isinstance(node.get(leaf), (list, dict)) or leaf in ("goals", "obstacles")):
        try:
            value = json.loads(value)
        except json.JSONDecodeError as e:
            raise OverrideError(f"parameter {name}: expected JSON for this list/table key ({e.msg} at column {e.colno})")
    node[leaf] = value


def apply_overrides(scenario: Any, overrides: Mapping[str, Any]) -> Any:
    """A :class:`continuum_nav.Scenario` with ``overrides`` (dotted key -> value) applied.

    Raises:
        OverrideError: ``parameter NAME:=VALUE: <what the scenario expected>``, one line.
    """
    from .. import Scenario

    if not overrides:
        return scenario
    d = scenario.to_dict()
    for name, value in overrides.items():
        if not name or any(not p for p in name.split(".")):
            raise OverrideError(f"parameter {name!r}: expected a dotted scenario key such as navigator.gain")
        if isinstance(value, (list, tuple)):
            value = list(value)
        _set(d, name, value)
        try:
            scenario = Scenario.from_dict(d)
        except ValueError as e:
            raise OverrideError(f"parameter {name}:={value!r}: {_clean(str(e))}") from None
        d = scenario.to_dict()
    return scenario
