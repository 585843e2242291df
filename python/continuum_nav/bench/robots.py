"""The robot of generated benchmark cases: a family's default, or a scenario file's ``[robot]``
table (``continuum-nav bench --robot FILE``).

A family generator takes ``robot`` = a ``[robot]`` table (a dict with the keys of the scenario
format, uniform or with ``segment`` tables) or None for its default; :func:`case_body` turns it
into the table written into every case and the :class:`~continuum_nav.bench.geometry._Body` whose
``scale`` sizes goals and obstacles to that robot.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path
from typing import Any

from .._core import Robot, Scenario
from .geometry import _Body

__all__ = ["case_body", "load_robot_table", "resolve_robot"]

#: A goal that makes a scenario of a lone ``[robot]`` table valid (never run: only the robot is read).
_PLACEHOLDER_GOALS = [{"position": [0.0, 0.0, 1.0]}]


def resolve_robot(table: dict[str, Any], where: str = "robot") -> dict[str, Any]:
    """The validated, complete ``[robot]`` table (every default filled in).

    Raises:
        ValueError: the table is not a valid robot (the scenario's message, prefixed by ``where``).
    """
    if not isinstance(table, dict):
        raise ValueError(f"{where}: expected a [robot] table, got {type(table).__name__}")
    try:
        return dict(Scenario.from_dict({"robot": table, "goals": _PLACEHOLDER_GOALS}).to_dict()["robot"])
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None


def load_robot_table(path: str | Path) -> dict[str, Any]:
    """The ``[robot]`` table of a scenario file (.toml or .json; the other tables are ignored),
    validated and complete.

    Raises:
        ValueError: the file cannot be read or parsed, has no ``robot`` table, or the table is
            invalid (the message names the file and the key).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as e:
        raise ValueError(f"{path}: cannot read ({e.strerror or e})") from None
    try:
        doc = json.loads(text) if path.suffix.lower() == ".json" else tomllib.loads(text)
    except (json.JSONDecodeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{path}: not valid {'JSON' if path.suffix.lower() == '.json' else 'TOML'}: {e}") from None
    if not isinstance(doc, dict) or "robot" not in doc:
        raise ValueError(f"{path}: expected a [robot] table (the robot to generate the cases for)")
    return resolve_robot(doc["robot"], where=f"{path}: robot")


def case_body(robot: dict[str, Any] | None, default: dict[str, Any]) -> tuple[dict[str, Any], _Body]:
    """(the ``[robot]`` table of the cases, the body to generate them on).

    Args:
        robot: a ``[robot]`` table, or None for ``default``.
        default: the family's default ``Robot.uniform`` keywords (its ``scale`` reference).

    Raises:
        ValueError: ``robot`` is not a valid robot table.
    """
    reference = Robot.uniform(**default)
    if robot is None:
        return dict(default), _Body(reference)
    table = resolve_robot(robot)
    built = Scenario.from_dict({"robot": table, "goals": _PLACEHOLDER_GOALS}).robot()
    return table, _Body(built, reference=reference)
