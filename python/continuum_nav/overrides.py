"""``KEY=VALUE`` overrides of scenario keys (``continuum-nav run --set navigator.gain=2``).

A key is a dotted path into the scenario's plain form (:meth:`continuum_nav.Scenario.to_dict`),
spelt as the scenario's error messages spell it: ``navigator.gain``, ``sensor.noise``,
``goals[0].position``, ``obstacles[1].radius`` (``goals.0.position`` works too). A value is read
as JSON (numbers, ``true``/``false``, lists, objects, quoted strings), anything else is a string:
``navigator.method=electric``. The result is validated once by
:meth:`continuum_nav.Scenario.from_dict`, so an unknown key or a bad value gives the scenario's own
one-line error naming the key path.
"""

from __future__ import annotations

import json
import re
from typing import Any, Sequence

from ._core import Scenario

__all__ = ["OverrideError", "apply_overrides", "parse_assignment", "parse_key"]

_PART = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


class OverrideError(ValueError):
    """A malformed ``KEY=VALUE`` item, or a key path that does not fit the scenario; the message
    starts with the item."""


def parse_key(key: str) -> list[str | int]:
    """``"goals[0].position"`` -> ``["goals", 0, "position"]`` (ValueError when malformed)."""
    path: list[str | int] = []
    for part in key.split("."):
        if part.isdigit():  # goals.0.position
            path.append(int(part))
            continue
        m = _PART.fullmatch(part)
        if m is None:
            raise ValueError(f"expected a dotted key such as navigator.gain or goals[0].position, got {key!r}")
        path.append(m.group(1))
        path += [int(i) for i in re.findall(r"\[(\d+)\]", m.group(2))]
    if not path or not isinstance(path[0], str):
        raise ValueError(f"expected a dotted key such as navigator.gain or goals[0].position, got {key!r}")
    return path


def parse_assignment(item: str) -> tuple[list[str | int], Any]:
    """``"navigator.gain=2"`` -> (``["navigator", "gain"]``, ``2``): the value as JSON, else the
    text itself (stripped). Raises :class:`OverrideError` naming the item."""
    key, sep, value = item.partition("=")
    if not sep or not key.strip():
        raise OverrideError(f"--set {item}: expected KEY=VALUE, e.g. navigator.gain=2")
    try:
        path = parse_key(key.strip())
    except ValueError as e:
        raise OverrideError(f"--set {item}: {e}") from None
    text = value.strip()
    try:
        parsed = json.loads(text)
    except json.JSONDecodeError:
        return path, text
    except RecursionError:
        parsed = None
    if (parsed is None and text != "null") or _depth(parsed) > MAX_DEPTH:
        raise OverrideError(f"--set {key.strip()}=...: expected a VALUE nested at most {MAX_DEPTH} lists or tables deep")
    return path, parsed


#: Deepest nesting of lists and tables a ``--set`` value may have (a scenario needs 3).
MAX_DEPTH = 16


def _depth(value: Any, limit: int = MAX_DEPTH + 1) -> int:
    """Nesting depth of lists and dicts in ``value`` (0 for a scalar), counted up to ``limit``."""
    if not isinstance(value, (list, dict)):
        return 0
    if limit <= 1:
        return 1
    items = value.values() if isinstance(value, dict) else value
    return 1 + max((_depth(v, limit - 1) for v in items), default=0)


def _label(path: Sequence[str | int]) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def _plain(value: Any) -> Any:
    """Tuples (fixed-size vectors in ``to_dict``) as lists, so that ``position[1]=...`` works."""
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _assign(data: dict[str, Any], path: list[str | int], value: Any, item: str) -> None:
    """Sets ``data[path] = value``; missing tables are created, ``list[len]`` appends."""
    node: Any = data
    for depth, step in enumerate(path):
        last = depth == len(path) - 1
        here = _label(path[: depth + 1])
        if isinstance(step, int):
            if not isinstance(node, list):
                raise OverrideError(f"--set {item}: {_label(path[:depth])} is not a list")
            if step > len(node):
                raise OverrideError(f"--set {item}: {here}: index beyond the {len(node)} entries (use {len(node)} to append one)")
            if step == len(node):
                node.append({} if not last else None)
        else:
            if not isinstance(node, dict):
                raise OverrideError(f"--set {item}: {_label(path[:depth]) or 'the scenario'} is not a table")
            if not last and node.get(step) is None:
                node[step] = [] if isinstance(path[depth + 1], int) else {}
        if last:
            node[step] = value
        else:
            node = node[step]


def apply_overrides(scenario: Scenario, items: Sequence[str]) -> Scenario:
    """A new scenario: ``scenario`` with every ``KEY=VALUE`` of ``items`` applied in order.

    Raises:
        OverrideError: a malformed item or a key path that does not fit, or the validation error of
            the result (``--set ITEM: <key path>: <what was expected>``).
    """
    from .console import core_message

    data = _plain(scenario.to_dict())
    for item in items:  # validated after each item, so that the error names the item at fault
        path, value = parse_assignment(item)
        _assign(data, path, value, item)
        try:
            scenario = Scenario.from_dict(data)
        except ValueError as e:
            raise OverrideError(f"--set {item}: {core_message(e)}") from None
    return scenario
